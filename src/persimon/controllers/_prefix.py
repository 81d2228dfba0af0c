r"""The margin LP on cell bases with cumulative-time variables (theory §4.1, sparse at scale).

On a cell basis (aligned or rectangular) robot ``r``'s Charnes–Cooper variables ``y_j = α_j/T``
enter a point row only through integrals of the slowness over the point's arcs. With one
**prefix** variable per cell breakpoint,

.. math::  Y_k = \sum_{j<k} Λ_j\, y_j \qquad (Y_0 = 0,\; k = 1..J),

the fraction of the lap spent up to arc length ``x`` inside cell ``i`` is
``F(x) = (1 − θ) Y_i + θ Y_{i+1}`` with ``θ = (x − s_i)/Λ_i``, extended periodically by
``F(x + L) = F(x) + Y_J``. An arc ``[a, b)`` takes the fraction ``F(b) − F(a)`` of the lap: at
most four non-zeros whatever the arc's length (two when both ends are cell boundaries, as on
aligned cells), where ``Φ(q)`` has one per cell under the arc. The LP becomes

.. math::

    \max B \quad\text{s.t.}\quad
    \sum_r c_r(q) \sum_{[a,b) \in F_r(q)} \bigl(F_r(b) - F_r(a)\bigr) - B \ge p(q), \qquad
    Y_{rJ} + Δ_r t_r = 1,

    Y_{r,k_1} - Y_{r,k_0} - t_r \sum_{j \in g} Λ_j / v_{\max,j} \ge 0, \qquad
    Y_{r,k_1} - Y_{r,k_0} - t_r \sum_{j \in g} Λ_j / v_{\min,j} \le 0

for every group ``g = [k_0, k_1)`` of consecutive cells. It is the same LP as
:mod:`persimon.controllers._margin` (``y_j = (Y_{j+1} − Y_j)/Λ_j``), with one exception that
loses nothing: breakpoints that no counted point row refers to are dropped and the cells on
either side merged. No point can tell how the time of a merged group is shared among its
cells, and the Minkowski sum of the cells' boxes is exactly the box of their total time, so the
optimum is unchanged; :func:`solve_prefix_margin_lp` then shares each group's time out within
every cell's limits.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.controllers._basis import Basis
from persimon.controllers._highs import (
    LinearProgram,
    SolverTolerances,
    Status,
    add_rows,
    first_rows,
    new_highs,
    pass_lp,
    status_of,
)
from persimon.controllers._margin import MarginResult, dedupe_rows
from persimon.controllers._objective import Optimum, Options
from persimon.controllers._overlap import arc_point_index
from persimon.controllers._problem import ControlProblem

if TYPE_CHECKING:
    import scipy.sparse as sps
else:
    from persimon._lazy import scipy_sparse as sps

__all__ = [
    "PREFIX_MIN_POINTS",
    "prefix_map",
    "prefix_optimum",
    "share_group_time",
    "solve_prefix_margin_lp",
    "uses_prefix",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


#: From this many points rectangular cells use prefix rows too (rows of ~20 cells per arc are
#: then the bulk of the time and memory of a solve; below it the Φ-row LP is kept as it is).
PREFIX_MIN_POINTS = 100_000


def uses_prefix(bases: Sequence[Basis], n_points: int = 0) -> bool:
    """Whether the margin LP is built on prefix variables.

    Always on aligned cells, where ``Φ`` rows are long (one entry per cell under an arc); on
    rectangular cells from :data:`PREFIX_MIN_POINTS` points. B-splines keep the ``Φ`` rows.
    """
    if all(b.kind == "aligned" for b in bases):
        return True
    return all(b.is_cells for b in bases) and n_points >= PREFIX_MIN_POINTS


def prefix_map(
    knots: ArrayLike, length: float, lo: ArrayLike, hi: ArrayLike
) -> sps.csr_array:
    r"""Coefficients of ``F(hi) − F(lo)`` on ``(Y_1, ..., Y_J)``, shape (K, J).

    ``knots`` (J + 1,) are the cell breakpoints from 0 to ``L``; ``lo <= hi <= lo + L``. Row
    ``k`` times ``Y`` is ``∫_{lo_k}^{hi_k} y(s) ds`` (periodic), i.e. ``interval_overlap @ y``.

    Examples
    --------
    ``F(2) − F(0.5) = Y_2 − Y_1/2``; ``[3, 5)`` wraps past ``L = 4``:
    ``F(5) − F(3) = (Y_1 + Y_3) − (Y_2 + Y_3)/2``.

    >>> prefix_map([0.0, 1.0, 2.0, 4.0], 4.0, [0.5, 3.0], [2.0, 5.0]).toarray().tolist()
    [[-0.5, 1.0, 0.0], [1.0, -0.5, 0.5]]
    """
    b = np.asarray(knots, dtype=np.float64)
    L = float(length)
    J = b.size - 1
    lo_a = np.asarray(lo, dtype=np.float64).ravel()
    hi_a = np.asarray(hi, dtype=np.float64).ravel()
    # Same reduction as interval_overlap: at most one lap.
    hi_a = np.minimum(hi_a, lo_a + L)
    k = lo_a.size
    rows: list[IntArray] = []
    cols: list[IntArray] = []
    vals: list[FloatArray] = []
    lam = np.diff(b)
    for x, sign in ((hi_a, 1.0), (lo_a, -1.0)):
        n = np.floor(x / L)
        u = x - n * L
        # Floating noise can leave u == L after the shift: that is the start of the next lap.
        wrap = u >= L
        n = np.where(wrap, n + 1, n)
        u = np.where(wrap, u - L, u)
        i = np.clip(np.searchsorted(b, u, side="right") - 1, 0, J - 1)
        theta = (u - b[i]) / lam[i]
        idx = np.arange(k, dtype=np.intp)
        # (1 − θ) Y_i + θ Y_{i+1} + n Y_J; Y_0 = 0 has no column (column c is Y_{c+1}).
        rows += [idx, idx, idx]
        cols += [i - 1, i, np.full(k, J - 1)]
        vals += [sign * (1.0 - theta), sign * theta, sign * n.astype(np.float64)]
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    v = np.concatenate(vals)
    ok = (c >= 0) & (v != 0.0)
    out = sps.csr_array((v[ok], (r[ok], c[ok])), shape=(k, J))
    out.sum_duplicates()
    out.eliminate_zeros()
    return out


def _point_rows(problem: ControlProblem, bases: Sequence[Basis], idx: IntArray) -> sps.csr_array:
    """``[c_1 Ψ_1, ..., c_n Ψ_n]`` for the points ``idx``: one row per point, O(arcs) each."""
    N = problem.n_points
    sel = np.zeros(N, dtype=bool)
    sel[idx] = True
    local = np.full(N, -1, dtype=np.intp)
    local[idx] = np.arange(idx.size)
    blocks = []
    for r, b in zip(problem.robots, bases, strict=True):
        owner = arc_point_index(r.arcs)
        keep = sel[owner]
        c = r.consumption[owner[keep]]
        per_arc = prefix_map(
            b.knots, b.length, np.asarray(r.arcs.start)[keep], np.asarray(r.arcs.end)[keep]
        )
        # Scale each arc row by its point's consumption and sum the arcs of a point.
        per_arc.data = per_arc.data * np.repeat(c, np.diff(per_arc.indptr))
        gather = sps.csr_array(
            (np.ones(c.size), (local[owner[keep]], np.arange(c.size))), shape=(idx.size, c.size)
        )
        blocks.append(sps.csr_array(gather @ per_arc))
    G = sps.csr_array(sps.hstack(blocks, format="csr"))
    G.sum_duplicates()
    G.eliminate_zeros()
    return G


def share_group_time(
    group_time: FloatArray, group: IntArray, Lambda: FloatArray, lower: FloatArray,
    upper: FloatArray,
) -> FloatArray:
    """Slowness per cell that spends ``group_time[g]`` seconds in each group, within the boxes.

    Each cell gets ``lo_j + θ_g (hi_j − lo_j)`` with one ``θ_g ∈ [0, 1]`` per group (a group
    with an unbounded cell gives all the excess to its first such cell).
    """
    G = group_time.size
    base = np.bincount(group, weights=Lambda * lower, minlength=G)
    unbounded = ~np.isfinite(upper)
    width = np.where(unbounded, 0.0, upper - lower)
    span = np.bincount(group, weights=Lambda * width, minlength=G)
    excess = np.maximum(group_time - base, 0.0)
    has_inf = np.bincount(group, weights=unbounded.astype(float), minlength=G) > 0
    theta = np.where(has_inf | (span <= 0), 0.0, np.minimum(excess / np.where(span > 0, span, 1.0),
                                                            1.0))
    alpha = lower + theta[group] * width
    if has_inf.any():
        cells = np.flatnonzero(unbounded)
        first = cells[np.concatenate(([True], group[cells][1:] != group[cells][:-1]))]
        alpha[first] = lower[first] + excess[group[first]] / Lambda[first]
    return np.asarray(alpha, dtype=np.float64)


def _restricted_lp(
    G: sps.csr_array, p: FloatArray, bases: Sequence[Basis], offs: IntArray, wait: FloatArray,
    keep_all: bool = False,
) -> tuple[LinearProgram, list[IntArray], IntArray]:
    """The LP over the point rows ``G`` with the breakpoints they do not refer to merged away.

    ``keep_all`` keeps every breakpoint (the columns are then those of ``G``).

    Returns the LP (columns: kept ``Y`` per robot, then ``t_r``, then ``B``), each robot's
    cell -> group map, and the offsets of the robots' kept columns.
    """
    n = len(bases)
    used = np.full(int(offs[-1]), keep_all)
    used[G.indices] = True
    keep_cols: list[IntArray] = []
    groups: list[IntArray] = []
    for r, b in enumerate(bases):
        u = used[offs[r] : offs[r + 1]].copy()
        u[-1] = True  # Y_J: the normalisation row
        kept = np.flatnonzero(u)  # column c is Y_{c+1}
        keep_cols.append(offs[r] + kept)
        # Cell j ends at knot j + 1 (column j): its group is the first kept column >= j.
        groups.append(np.searchsorted(kept, np.arange(b.size), side="left").astype(np.intp))
    g_offs = np.concatenate(([0], np.cumsum([k.size for k in keep_cols]))).astype(np.intp)
    n_y = int(g_offs[-1])
    n_col = n_y + n + 1
    rows_i: list[NDArray[np.generic]] = []
    rows_j: list[NDArray[np.generic]] = []
    rows_v: list[NDArray[np.generic]] = []
    lo_l: list[FloatArray] = []
    hi_l: list[FloatArray] = []
    r0 = 0
    for r, (b, grp) in enumerate(zip(bases, groups, strict=True)):
        m = int(g_offs[r + 1] - g_offs[r])
        c0 = int(g_offs[r])
        t_col = n_y + r
        finite = np.isfinite(b.upper)
        glo = np.bincount(grp, weights=b.Lambda * b.lower, minlength=m)
        ghi = np.bincount(grp, weights=np.where(finite, b.Lambda * b.upper, 0.0), minlength=m)
        inf_up = np.bincount(grp, weights=(~finite).astype(float), minlength=m) > 0
        # With waiting Δ_r per lap the lap lasts T_r + Δ_r and t_r = 1/(T_r + Δ_r).
        rows_i.append(np.array([r0, r0]))
        rows_j.append(np.array([c0 + m - 1, t_col]))
        rows_v.append(np.array([1.0, wait[r]]))
        lo_l.append(np.ones(1))
        hi_l.append(np.ones(1))
        r0 += 1
        # Group g's time fraction is Y_(end of g) − Y_(end of g − 1) (Y_0 = 0 has no column).
        g = np.arange(m)
        for bound, lo_v, hi_v, which in ((glo, 0.0, np.inf, g), (ghi, -np.inf, 0.0, g[~inf_up])):
            k = which.size
            ridx = r0 + np.arange(k)
            has_prev = which >= 1
            rows_i += [ridx, ridx[has_prev], ridx]
            rows_j += [c0 + which, c0 + which[has_prev] - 1, np.full(k, t_col)]
            rows_v += [np.ones(k), -np.ones(int(has_prev.sum())), -bound[which]]
            lo_l.append(np.full(k, lo_v))
            hi_l.append(np.full(k, hi_v))
            r0 += k
    k = G.shape[0]
    pts = sps.csr_array(
        sps.hstack(
            [
                G[:, np.concatenate(keep_cols)],
                sps.csr_array((k, n)),
                sps.csr_array((-np.ones(k), (np.arange(k), np.zeros(k, dtype=np.intp))),
                              shape=(k, 1)),
            ],
            format="csr",
        )
    )
    A_fix = sps.csr_array(
        (np.concatenate(rows_v), (np.concatenate(rows_i), np.concatenate(rows_j))),
        shape=(r0, n_col),
    )
    A = sps.csr_array(sps.vstack([A_fix, pts], format="csr"))
    A.eliminate_zeros()  # a zero waiting time adds no coefficient
    cost = np.zeros(n_col)
    cost[-1] = -1.0  # maximise B
    col_lo = np.zeros(n_col)
    col_lo[-1] = -np.inf
    lp = LinearProgram(
        cost,
        col_lo,
        np.full(n_col, np.inf),
        A,
        np.concatenate([*lo_l, p]),
        np.concatenate([*hi_l, np.full(k, np.inf)]),
    )
    return lp, groups, g_offs


def solve_prefix_margin_lp(
    problem: ControlProblem,
    idx: IntArray,
    bases: Sequence[Basis],
    *,
    row_generation: bool | None = None,
    tolerance: float = 1e-9,
    initial_rows: int = 250,
    max_rounds: int = 200,
) -> MarginResult:
    """Solve §4.1 on prefix variables for the counted points ``idx`` (cell bases only).

    Same contract and result as :func:`persimon.controllers._margin.solve_margin_lp`:
    duplicate rows merged, coefficients ``α_r`` per original cell, periods ``T_r``.

    Row generation (automatic above ``initial_rows`` distinct rows) rebuilds a small LP each
    round: only the breakpoints that the active point rows refer to are kept, the cells between
    them merged. That LP's optimum ``B`` is at least the full one; its time per group is shared
    out among the group's cells (:func:`share_group_time`) and every point's slack is computed
    with one sparse mat-vec on the full prefix rows. When no point is violated by more than
    ``tolerance`` times the largest ``p`` or ``c``, the controller holds ``B`` on all points
    and is optimal; otherwise the most violated rows join (their breakpoints split the groups)
    and the LP is rebuilt.
    """
    t0 = time.perf_counter()
    n = len(bases)
    wait = np.asarray(problem.waiting, dtype=np.float64)
    offs = np.concatenate(([0], np.cumsum([b.size for b in bases]))).astype(np.intp)
    Gc, pd, _ = dedupe_rows(_point_rows(problem, bases, idx), problem.production[idx])
    Gd = Gc.to_scipy()
    N = Gd.shape[0]
    scale = max(
        float(np.max(np.abs(pd), initial=0.0)),
        max(float(np.max(r.consumption, initial=0.0)) for r in problem.robots),
        1e-300,
    )
    tol = tolerance * scale
    if row_generation is None:
        row_generation = initial_rows < N
    if row_generation and initial_rows < N:
        # Start from a stratified sample plus the worst points at v = v_max everywhere.
        y_ref = np.concatenate(
            [np.cumsum(b.Lambda * b.lower) / float(b.Lambda @ b.lower) for b in bases]
        )
        ref_slack = Gd @ y_ref - pd
        active = first_rows(ref_slack, initial_rows)
    else:
        active = np.arange(N)
    in_active = np.zeros(N, dtype=bool)
    in_active[active] = True
    rounds = iterations = 0
    status, text = Status.ERROR, "not run"
    coefs: list[FloatArray] = []
    periods = np.full(n, np.nan)
    margin = float("nan")
    # Rectangular cells: every breakpoint is soon referred to, so nothing merges; the LP is
    # then built once and the new rows added to it (the dual simplex warm-starts).
    static = not any(b.kind == "aligned" for b in bases)
    h = None
    while True:
        if h is None or not static:
            lp, groups, g_offs = _restricted_lp(
                Gd[active], pd[active], bases, offs, wait, keep_all=static
            )
            h = new_highs()
            pass_lp(h, lp)
        h.run()
        rounds += 1
        iterations += int(h.getInfo().simplex_iteration_count)
        status, text = status_of(h)
        if status is not Status.OPTIMAL:
            break
        x = np.asarray(h.getSolution().col_value, dtype=np.float64)
        n_y = int(g_offs[-1])
        margin = float(x[-1])
        coefs, y_full = [], []
        for r, (b, grp) in enumerate(zip(bases, groups, strict=True)):
            t_r = float(x[n_y + r])
            Y = x[g_offs[r] : g_offs[r + 1]]
            group_time = np.diff(np.concatenate(([0.0], Y))) / t_r  # seconds per group
            # Tiny solver noise can put α a hair outside its box; the box is the speed limit.
            alpha = np.clip(share_group_time(group_time, grp, b.Lambda, b.lower, b.upper),
                            b.lower, b.upper)
            coefs.append(alpha)
            periods[r] = float(b.Lambda @ alpha)
            y_full.append(np.cumsum(b.Lambda * alpha) / (periods[r] + wait[r]))
        v = pd + margin - Gd @ np.concatenate(y_full)
        new = np.flatnonzero((v > tol) & ~in_active)
        if new.size == 0:
            break
        if rounds >= max_rounds:
            status, text = Status.LIMIT, f"row generation stopped after {rounds} rounds"
            break
        # A cold solve of a small LP per round: grow the active set geometrically; warm
        # starts prefer smaller batches (as in _highs.solve_with_rows).
        k = max(initial_rows, active.size // 2 if static else active.size)
        if new.size > k:
            new = new[np.argpartition(-v[new], k)[:k]]
        in_active[new] = True
        active = np.flatnonzero(in_active)
        if static:
            m = new.size
            minus_b = sps.csr_array(
                (-np.ones(m), (np.arange(m), np.zeros(m, dtype=np.intp))), shape=(m, 1)
            )
            block = sps.hstack([Gd[new], sps.csr_array((m, n)), minus_b], format="csr")
            add_rows(h, sps.csr_array(block), pd[new], np.full(m, np.inf))
    seconds = time.perf_counter() - t0
    if status is not Status.OPTIMAL:
        return MarginResult(
            status, text, tuple(np.zeros(0) for _ in bases), np.full(n, np.nan),
            float("nan"), int(active.size), N, rounds, iterations, seconds,
        )
    assert h is not None
    # HiGHS's own tolerances on this (unscaled) model; rows left out hold to `tol`.
    tols = SolverTolerances.of(h, int(h.getNumCol()))
    return MarginResult(
        Status.OPTIMAL, text, tuple(coefs), periods, margin, int(active.size), N, rounds,
        iterations, seconds, tolerances=tols, row_tolerance=tol,
    )


def prefix_optimum(
    problem: ControlProblem, bases: list[Basis], counted: NDArray[np.bool_], options: Options
) -> Optimum:
    """The margin objective's :class:`Optimum` from the prefix LP (first stage only)."""
    res = solve_prefix_margin_lp(
        problem, np.flatnonzero(counted), bases, row_generation=options.row_generation
    )
    stats = {
        "rows_used": res.rows_used,
        "rows_distinct": res.rows_total,
        "rounds": res.rounds,
        "iterations": res.iterations,
        "lp_seconds": res.seconds,
        "formulation": "prefix",
    }
    return Optimum(
        res.status, res.message, res.coefficients, res.margin, stats,
        tolerances=res.tolerances, row_tolerance=res.row_tolerance, scale=1.0,
    )
