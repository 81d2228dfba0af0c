r"""The LPs of synchronised plans for fixed event orders (theory §12).

Columns of the minmax LP: ``[α_1 (J_1), ..., α_n (J_n), θ_1..θ_n, T, Z̄]``. Every event is the
time at which robot ``r`` passes unwrapped arc length ``s`` in lap copy ``i``, plus ``k`` periods:

.. math::  t = θ_r + A_r(s \bmod L_r)\,α_r + (\lfloor s/L_r \rfloor + i)/m_r\,T + k\,T,

linear and homogeneous in ``(α, θ, T)`` (``Λ_r α_r = T/m_r`` replaces whole laps, so a row
never holds a full lap of cells). For fixed cyclic orders of the events at every point and in
every zone, the window rows are exact (theory §12) and the zone rows keep the occupancy intervals
of different robots apart by the gap ``g``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import as_scipy
from persimon.controllers._basis import Basis
from persimon.controllers._problem import ControlProblem

if TYPE_CHECKING:
    import scipy.sparse as sps
else:
    from persimon._lazy import scipy_sparse as sps

__all__ = [
    "ZONE_GUARD",
    "Layout",
    "OrderState",
    "Plan",
    "ZoneSpec",
    "arc_event_rows",
    "build_rows",
    "event_rows",
    "plan_vector",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Every hand-over of a zone between two robots keeps ``ZONE_GUARD · T`` (s) on top of the gap:
#: ten times HiGHS's 1e-7 feasibility tolerance relative to the period, the scale the
#: certificate checks event times to, so rounding never decides who is first (theory §12).
ZONE_GUARD = 1e-6


@dataclass(frozen=True)
class ZoneSpec:
    """One zone for the LP: per member, its robot index and occupancy stretch (m).

    ``start[k]`` is the stop point in ``[0, L)`` and ``end[k] > start[k]`` the unwrapped exit.
    ``gap[a][b]`` is the time gap (s) required between robots ``a`` and ``b``.
    """

    id: int
    robots: tuple[int, ...]
    start: tuple[float, ...]
    end: tuple[float, ...]
    gap: dict[tuple[int, int], float]


@dataclass(frozen=True, eq=False)
class Plan:
    """A synchronised plan: slowness per robot, phases (s) and the common period (s)."""

    alphas: tuple[FloatArray, ...]
    thetas: FloatArray
    period: float


@dataclass(frozen=True, eq=False)
class Layout:
    """Column layout shared by every LP of one problem."""

    bases: tuple[Basis, ...]
    laps: tuple[int, ...]
    offsets: tuple[int, ...]  # first α column of each robot
    theta: int  # first θ column
    t_col: int
    z_col: int

    @classmethod
    def of(cls, bases: Sequence[Basis], laps: Sequence[int]) -> Layout:
        off = np.concatenate(([0], np.cumsum([b.size for b in bases])))
        n = len(bases)
        J = int(off[-1])
        return cls(tuple(bases), tuple(int(m) for m in laps), tuple(int(o) for o in off[:-1]),
                   J, J + n, J + n + 1)

    @property
    def n_cols(self) -> int:
        """Number of LP columns."""
        return self.z_col + 1


def plan_vector(layout: Layout, plan: Plan) -> FloatArray:
    """The plan as an LP column vector (``Z̄ = 0``)."""
    x = np.zeros(layout.n_cols)
    for o, a in zip(layout.offsets, plan.alphas, strict=True):
        x[o : o + a.size] = a
    x[layout.theta : layout.theta + len(layout.bases)] = plan.thetas
    x[layout.t_col] = plan.period
    return x


def event_rows(layout: Layout, robot: int, s: FloatArray, copy: IntArray) -> sps.csr_array:
    """Expression rows (K, n_cols) of the times robot ``robot`` passes unwrapped ``s``."""
    b = layout.bases[robot]
    L = b.length
    m = layout.laps[robot]
    s = np.asarray(s, dtype=np.float64)
    laps = np.floor(s / L)
    sw = s - laps * L
    K = s.size
    # The shorter of [0, s) and [s, L) keeps each row sparse: A(s) = Λ - ∫_s^L β.
    back = sw > 0.5 * L
    lo = np.where(back, sw, 0.0)
    hi = np.where(back, L, sw)
    A = sps.csr_array(sps.diags_array(np.where(back, -1.0, 1.0)) @ as_scipy(b.integrate(lo, hi)))
    t_coef = (laps + np.asarray(copy) + back) / m
    o = layout.offsets[robot]
    rows = sps.coo_array(A)
    r = np.concatenate((rows.row, np.arange(K), np.arange(K)))
    c = np.concatenate((rows.col + o, np.full(K, layout.theta + robot), np.full(K, layout.t_col)))
    v = np.concatenate((rows.data, np.ones(K), t_coef))
    return sps.csr_array((v, (r, c)), shape=(K, layout.n_cols))


@dataclass
class OrderState:
    """Ranks of every event from the previous reading, to break ties against them."""

    point_rank: dict[int, IntArray]
    zone_rank: dict[int, IntArray]


def arc_event_rows(problem: ControlProblem, layout: Layout) -> tuple[sps.csr_array, list[int], int]:
    """Rows of every arc end of every robot and lap copy: ``[entries; exits]`` per robot.

    Returns ``(E, base, n)``: the stacked expression rows, the first row of each robot's block
    and the number of rows. Robot ``r``'s block holds, for lap copy ``i`` and arc ``k``, its
    entry at ``base[r] + i K_r + k`` and its exit ``K_r m_r`` rows further.
    """
    base: list[int] = []
    blocks = []
    n = 0
    for r, rp in enumerate(problem.robots):
        a = np.asarray(rp.arcs.start, dtype=np.float64)
        e = np.asarray(rp.arcs.end, dtype=np.float64)
        m = layout.laps[r]
        cp = np.repeat(np.arange(m), a.size)
        blocks.append(event_rows(layout, r, np.concatenate((np.tile(a, m), np.tile(e, m))),
                                 np.concatenate((cp, cp))))
        base.append(n)
        n += 2 * a.size * m
    return sps.csr_array(sps.vstack(blocks, format="csr")), base, n


def _ranks(values: FloatArray, period: float, previous: IntArray | None) -> IntArray:
    """Order of reduced event times; near-ties go against the previous order (theory §12)."""
    tol = 1e-7 * period
    key = values.copy()
    if previous is not None and previous.size == values.size:
        key = key - tol * previous / max(previous.size, 1)
    order = np.argsort(key, kind="stable")
    rank = np.empty(values.size, dtype=np.intp)
    rank[order] = np.arange(values.size)
    return rank


class _Rows:
    """COO triplets of combination rows over events, plus a T coefficient per row."""

    def __init__(self) -> None:
        self.r: list[IntArray] = []
        self.e: list[IntArray] = []
        self.v: list[FloatArray] = []
        self.t: list[FloatArray] = []
        self.n = 0

    def add(self, r: IntArray, e: IntArray, v: FloatArray, t: FloatArray) -> None:
        self.r.append(r + self.n)
        self.e.append(e)
        self.v.append(v)
        self.t.append(t)
        self.n += t.size

    def matrix(self, E: sps.csr_array, t_col: int) -> sps.csr_array:
        if self.n == 0:
            return sps.csr_array((0, E.shape[1]))
        D = sps.csr_array(
            (np.concatenate(self.v), (np.concatenate(self.r), np.concatenate(self.e))),
            shape=(self.n, E.shape[0]),
        )
        Tc = sps.csr_array(
            (np.concatenate(self.t), (np.arange(self.n), np.full(self.n, t_col))),
            shape=(self.n, E.shape[1]),
        )
        out = sps.csr_array(D @ E + Tc)
        out.sum_duplicates()
        big = max(1.0, float(np.max(np.abs(out.data), initial=0.0)))
        out.data[np.abs(out.data) < 1e-14 * big] = 0.0
        out.eliminate_zeros()
        return out


@dataclass(frozen=True, eq=False)
class OrderRows:
    """Rows of one order reading: ``order ≥ 0``, ``zone ≥ gap``, ``window - Z̄ ≤ 0``."""

    order: sps.csr_array
    zone: sps.csr_array
    zone_gap: FloatArray
    window: sps.csr_array
    changed: int


def build_rows(
    problem: ControlProblem,
    layout: Layout,
    plan: Plan,
    zones: Sequence[ZoneSpec],
    points: IntArray,
    state: OrderState | None,
    *,
    with_points: bool = True,
) -> tuple[OrderRows, OrderState]:
    """Read the event orders of ``plan`` and build the rows that fix them (theory §12)."""
    x = plan_vector(layout, plan)
    T = plan.period
    blocks: list[sps.csr_array] = []
    n_ev = 0
    order, window, zone = _Rows(), _Rows(), _Rows()
    gaps: list[float] = []
    new = OrderState({}, {})
    changed = 0
    p = problem.production
    if with_points:
        # Every arc end of every robot and lap copy, once: [entries; exits] per robot, each
        # reduced into [0, T) by whole periods (the shift goes into its T column).
        E_ev, base, n_ev = arc_event_rows(problem, layout)
        vals_all = E_ev @ x
        shift_all = -np.floor(vals_all / T)
        red_all = vals_all + shift_all * T
        blocks.append(sps.csr_array(E_ev + sps.csr_array(
            (shift_all, (np.arange(n_ev), np.full(n_ev, layout.t_col))), shape=E_ev.shape)))
        for q in points:
            ids_in, ids_out, cons_l = [], [], []
            for r, rp in enumerate(problem.robots):
                c = float(rp.consumption[q])
                lo, hi = int(rp.arcs.indptr[q]), int(rp.arcs.indptr[q + 1])
                if c <= 0 or hi == lo:
                    continue
                Kr, m = int(np.asarray(rp.arcs.start).size), layout.laps[r]
                idx = (np.arange(m)[:, None] * Kr + np.arange(lo, hi)[None, :]).ravel()
                ids_in.append(base[r] + idx)
                ids_out.append(base[r] + Kr * m + idx)
                cons_l.append(np.full(idx.size, c))
            if not ids_in:
                continue
            ev = np.concatenate(ids_in + ids_out)  # local: entries 0..K-1, then exits
            K = ev.size // 2
            prev = state.point_rank.get(int(q)) if state is not None else None
            rank = _ranks(red_all[ev], T, prev)
            if prev is not None and not np.array_equal(prev, rank):
                changed += 1
            new.point_rank[int(q)] = rank
            twoK = rank.size
            by_rank = np.empty(twoK, dtype=np.intp)
            by_rank[rank] = np.arange(twoK)
            gl = ev[by_rank]  # global event index of each rank
            # Cyclic order: x_{k+1} - x_k >= 0, x_0 + T - x_{2K-1} >= 0.
            nk = twoK
            rr = np.repeat(np.arange(nk), 2)
            ee = np.stack((np.roll(gl, -1), gl), axis=1).ravel()
            vv = np.tile([1.0, -1.0], nk)
            tt = np.zeros(nk)
            tt[-1] = 1.0
            order.add(rr, ee, vv, tt)
            # Intervals: entry rank, exit rank, wrap, consumption.
            ra = rank[:K]
            re = rank[K:]
            ci = np.concatenate(cons_l)
            wrap = (re < ra).astype(np.intp)
            # Window (u = exit of P, t = entry of Q), keys = shift * 2K + rank.
            u_key = re[:, None] * np.ones((1, K), dtype=np.intp)  # (P, Q)
            t_key = np.where(ra[None, :] > re[:, None], 0, 1) * twoK + ra[None, :]
            js = np.array([-1, 0, 1])
            a_key = js[:, None] * twoK + ra[None, :]  # (3, I)
            e_key = (js[:, None] + wrap[None, :]) * twoK + re[None, :]
            U = u_key[:, :, None, None]
            Tk = t_key[:, :, None, None]
            A = a_key[None, None, :, :]
            Ek = e_key[None, None, :, :]
            A = np.broadcast_to(A, (K, K, 3, K))
            Ek = np.broadcast_to(Ek, (K, K, 3, K))
            on = (Tk > A) & (Ek > U)
            lo_k = np.maximum(A, U)
            hi_k = np.minimum(Ek, Tk)
            cc = np.broadcast_to(ci[None, None, None, :], on.shape)
            row_id = np.broadcast_to(np.arange(K * K).reshape(K, K, 1, 1), on.shape)
            pq = float(p[q])
            hi_sel, lo_sel, c_sel, r_sel = hi_k[on], lo_k[on], cc[on], row_id[on]
            wr = np.concatenate((np.arange(K * K), np.arange(K * K), r_sel, r_sel))
            keys = np.concatenate((Tk.reshape(-1), U.reshape(-1), hi_sel, lo_sel))
            coef = np.concatenate(
                (np.full(K * K, pq), np.full(K * K, -pq), -c_sel, c_sel)
            )
            tsum = np.asarray(
                np.bincount(wr, weights=coef * (keys // twoK), minlength=K * K), dtype=np.float64
            )
            window.add(wr, gl[keys % twoK], coef, tsum)
    for z in zones:
        starts, ends, who = [], [], []
        for r, s0, s1 in zip(z.robots, z.start, z.end, strict=True):
            for i in range(layout.laps[r]):
                starts.append((r, s0, i))
                ends.append((r, s1, i))
                who.append(r)
        M = len(who)
        rob = np.asarray(who)
        Es = sps.vstack([event_rows(layout, r, np.array([s]), np.array([i]))
                         for r, s, i in starts], format="csr")
        Ee = sps.vstack([event_rows(layout, r, np.array([s]), np.array([i]))
                         for r, s, i in ends], format="csr")
        vals = Es @ x
        shift = -np.floor(vals / T)
        prev = state.zone_rank.get(z.id) if state is not None else None
        rank = _ranks(vals + shift * T, T, prev)
        if prev is not None and not np.array_equal(prev, rank):
            changed += 1
        new.zone_rank[z.id] = rank
        sh = sps.csr_array((shift, (np.arange(M), np.full(M, layout.t_col))), shape=Es.shape)
        blocks.append(sps.csr_array(Es + sh))
        blocks.append(sps.csr_array(Ee + sh))
        by_rank = np.empty(M, dtype=np.intp)
        by_rank[rank] = np.arange(M)
        s_gl = n_ev + by_rank
        e_gl = n_ev + M + by_rank
        nxt = np.roll(np.arange(M), -1)
        rr = np.repeat(np.arange(M), 2)
        ee = np.stack((s_gl[nxt], e_gl), axis=1).ravel()
        vv = np.tile([1.0, -1.0], M)
        ra, rb = rob[by_rank], rob[by_rank[nxt]]
        tt = np.zeros(M)
        tt[-1] = 1.0
        # Hand-over between different robots: also ZONE_GUARD · T (rounding, not timing).
        tt -= np.where(ra != rb, ZONE_GUARD, 0.0)
        zone.add(rr, ee, vv, tt)
        gaps += [0.0 if a == b else z.gap[(min(a, b), max(a, b))] for a, b in zip(ra, rb,
                                                                                 strict=True)]
        n_ev += 2 * M
    E_all = (sps.vstack(blocks, format="csr") if blocks
             else sps.csr_array((0, layout.n_cols)))
    rows = OrderRows(
        order.matrix(E_all, layout.t_col),
        zone.matrix(E_all, layout.t_col),
        np.asarray(gaps, dtype=np.float64),
        window.matrix(E_all, layout.t_col),
        changed,
    )
    return rows, new
