"""The start plans, LPs and certificate of synchronised plans (theory §12).

``seed_plan`` (full speed, greedy phases), the three LPs for fixed event orders (``margin_plan``,
``fast_plan``, ``minmax_plan``, built on :mod:`persimon.controllers._sync_lp`) and ``certify``
(the exact steady-state peak by simulating one period from the periodic state).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from persimon.controllers._highs import LinearProgram, Status, solve_with_rows
from persimon.controllers._problem import ControlProblem
from persimon.controllers._sync_lp import Layout, OrderState, Plan, ZoneSpec, build_rows
from persimon.controllers._verify import counted_points
from persimon.motion import DrivableProfile, SpeedProfile, Trajectory

if TYPE_CHECKING:
    import scipy.sparse as sps
else:
    from persimon._lazy import scipy_sparse as sps

__all__ = [
    "certify",
    "certify_motions",
    "fast_plan",
    "full_speed",
    "margin_plan",
    "minmax_plan",
    "phase_seed",
    "seed_plan",
    "verify_tol",
]

FloatArray = NDArray[np.float64]

#: Phases tried per robot by the greedy start.
PHASE_GRID = 240

def _profiles(layout: Layout, plan: Plan) -> tuple[SpeedProfile, ...]:
    return tuple(b.render(a) for b, a in zip(layout.bases, plan.alphas, strict=True))


def certify(
    problem: ControlProblem, layout: Layout, plan: Plan
) -> tuple[tuple[SpeedProfile, ...], FloatArray, float]:
    """Profiles, start arc lengths (m) and the exact steady-state peak of ``plan``."""
    profiles = _profiles(layout, plan)
    T = plan.period
    starts = np.array(
        [
            float(pr.position_after(float((-th) % pr.period), 0.0)) % pr.length
            for pr, th in zip(profiles, plan.thetas, strict=True)
        ]
    )
    return profiles, starts, certify_motions(problem, profiles, starts, T)


def certify_motions(problem: ControlProblem, motions: Sequence[SpeedProfile | DrivableProfile],
                    starts: FloatArray, T: float) -> float:
    """Exact steady-state peak (counted points) of ``motions`` from ``starts`` on period ``T``.

    One period from ``Z = 0`` reaches the periodic state (windows longer than ``T`` never win,
    theory §12), so the peak over the following period, simulated exactly, is the peak.
    """
    from persimon.sim._events import integrate

    trajs = [Trajectory.from_profile(pr, float(s0), 2.0 * T)
             for pr, s0 in zip(motions, starts, strict=True)]
    arcs = [r.arcs for r in problem.robots]
    c = np.stack([r.consumption for r in problem.robots])
    N = problem.n_points
    p = np.asarray(problem.production, dtype=np.float64)
    one = integrate(arcs, c, p.copy(), trajs, 0.0, T, np.zeros(N), np.array([0.0, T]),
                    chunk_duration=T)
    two = integrate(arcs, c, p.copy(), trajs, T, 2.0 * T, one.final, np.array([T, 2.0 * T]),
                    chunk_duration=T)
    mask = counted_points(problem)
    return float(np.max(two.peak[mask], initial=0.0))


def seed_plan(layout: Layout, zones: Sequence[ZoneSpec], k: int) -> Plan:
    """Full speed scaled to one period; phases placed greedily (seed ``k``).

    Robots are placed one after the other (scenario order for seed 0, a drawn order after);
    each takes the phase, on a grid of :data:`PHASE_GRID` over its lap, whose zone occupancies
    overlap least with those already placed (each widened by twice the gap). The LPs then
    remove what overlap remains; this only picks the zone orders.
    """
    alphas, T0 = full_speed(layout)
    n = len(layout.bases)
    rng = np.random.default_rng(k)
    # Occupancy intervals relative to θ_r = 0: (zone, start, end, gap) per robot.
    occ: list[list[tuple[int, float, float]]] = [[] for _ in range(n)]
    for zi, z in enumerate(zones):
        for r, s0, s1 in zip(z.robots, z.start, z.end, strict=True):
            b, a, m = layout.bases[r], alphas[r], layout.laps[r]
            t0 = float((b.integrate([0.0], [s0]) @ a)[0])
            t1 = t0 + float((b.integrate([s0], [s1]) @ a)[0])
            for i in range(m):
                occ[r].append((zi, t0 + i * T0 / m, t1 + i * T0 / m))
    gap = max((g for z in zones for g in z.gap.values()), default=0.0)
    order = list(range(n)) if k == 0 else list(rng.permutation(n))
    thetas = np.zeros(n)
    placed: list[tuple[int, float, float]] = []
    for r in order:
        lap = T0 / layout.laps[r]
        cand = np.linspace(0.0, lap, PHASE_GRID, endpoint=False)
        cost = np.zeros(cand.size)
        for zi, t0, t1 in occ[r]:
            for zj, u0, u1 in placed:
                if zj != zi:
                    continue
                for sh in (-T0, 0.0, T0):
                    lo = np.maximum(cand + t0 - 2 * gap, u0 + sh)
                    hi = np.minimum(cand + t1 + 2 * gap, u1 + sh)
                    cost += np.maximum(hi - lo, 0.0)
        best = np.flatnonzero(cost <= cost.min() + 1e-12 * T0)
        # Among the best phases take the middle of a run of them (the most room either side).
        th = float(cand[best[best.size // 2]]) if k == 0 else float(cand[rng.choice(best)])
        thetas[r] = th
        placed += [(zi, (t0 + th) % T0, (t0 + th) % T0 + (t1 - t0)) for zi, t0, t1 in occ[r]]
    thetas -= thetas[0]
    return Plan(alphas, thetas, T0)


def full_speed(layout: Layout) -> tuple[tuple[FloatArray, ...], float]:
    """Slowness of every robot at full speed scaled to the shortest common period, and it."""
    per = [float(b.Lambda @ b.lower) for b in layout.bases]
    T0 = max(m * t for m, t in zip(layout.laps, per, strict=True))
    alphas = tuple(
        np.clip(b.lower * T0 / (m * t), b.lower, b.upper)
        for b, m, t in zip(layout.bases, layout.laps, per, strict=True)
    )
    return alphas, T0


def phase_seed(layout: Layout, j: int, count: int) -> Plan:
    """Full speed scaled to one period, phases spread by a Kronecker sequence (start ``j``).

    Robot ``r >= 1`` starts at the fraction ``frac(j a_r + 1/(2 count))`` of its lap, with
    ``a_r = g^{-r}`` and ``g`` the root of ``g^n = g + 1`` (the R-sequence, well spread in
    every dimension), so ``count`` starts cover the phase torus evenly for any number of
    robots; the zone orders they imply are then made conflict-free by the shortest-period LP.
    """
    alphas, T0 = full_speed(layout)
    n = len(layout.bases)
    g = 2.0
    for _ in range(60 if n > 1 else 0):  # Newton on g^n = g + 1 (the golden ratio for n = 2)
        g -= (g**n - g - 1.0) / (n * g ** (n - 1) - 1.0)
    frac = np.array([(j * g ** (-r) + 0.5 / count) % 1.0 if r else 0.0 for r in range(n)])
    thetas = frac * np.array([T0 / m for m in layout.laps])
    return Plan(alphas, thetas, T0)


def _plan_of(layout: Layout, x: FloatArray, scale: float = 1.0) -> Plan:
    n = len(layout.bases)
    alphas = tuple(
        np.clip(x[o : o + b.size] / scale, b.lower, b.upper)
        for o, b in zip(layout.offsets, layout.bases, strict=True)
    )
    # One period for all: the mean of m_r Λ_r α_r (they agree to the solver tolerance).
    T = float(np.mean([m * float(b.Lambda @ a) for m, b, a in zip(layout.laps, layout.bases,
                                                                     alphas, strict=True)]))
    return Plan(alphas, x[layout.theta : layout.theta + n] / scale, T)


def _period_rows(layout: Layout, t_weight: float) -> sps.csr_array:
    """``m_r Λ_r α_r − t_weight · T = 0`` for every robot (``t_weight = 0``: Charnes–Cooper)."""
    rows, cols, vals = [], [], []
    for r, (o, b, m) in enumerate(zip(layout.offsets, layout.bases, layout.laps, strict=True)):
        rows += [r] * b.size
        cols += list(range(o, o + b.size))
        vals += list(m * b.Lambda)
        if t_weight:
            rows.append(r)
            cols.append(layout.t_col)
            vals.append(-t_weight)
    return sps.csr_array((vals, (rows, cols)), shape=(len(layout.bases), layout.n_cols))


def _coverage_rows(problem: ControlProblem, layout: Layout, phis: Sequence[sps.csr_array],
                   idx: NDArray[np.intp]) -> sps.csr_array:
    """``Σ_r m_r c_r Φ_r(q) α_r`` for the points ``idx``, in the LP columns."""
    blocks = []
    for r, ph, m in zip(problem.robots, phis, layout.laps, strict=True):
        blocks.append(sps.csr_array(sps.diags_array(m * r.consumption[idx]) @ ph[idx]))
    n = len(layout.bases)
    blocks.append(sps.csr_array((idx.size, n + 2)))
    return sps.csr_array(sps.hstack(blocks, format="csr"))


def _with_col(M: sps.csr_array, col: int, values: FloatArray, *, add: bool = False
              ) -> sps.csr_array:
    """``M`` with column ``col`` replaced by (or, with ``add``, increased by) ``values``."""
    M = sps.csr_array(M)
    n = M.shape[0]
    V = sps.csr_array((np.asarray(values, dtype=np.float64), (np.arange(n), np.full(n, col))),
                      shape=M.shape)
    if not add:
        keep = np.ones(M.shape[1])
        keep[col] = 0.0
        M = sps.csr_array(M @ sps.diags_array(keep))
    return sps.csr_array(M + V)


def _solve(lp: LinearProgram) -> tuple[Status, str, FloatArray, int]:
    rg = solve_with_rows(
        lp, 0, lambda i: (sps.csr_array((0, lp.cost.size)), np.zeros(0), np.zeros(0)),
        lambda x: np.zeros(0), None, tolerance=0.0, batch=1,
    )
    return rg.status, rg.message, rg.x, rg.iterations


def _col_bounds(layout: Layout) -> tuple[FloatArray, FloatArray]:
    n = len(layout.bases)
    lo = np.concatenate([b.lower for b in layout.bases] + [np.full(n, -np.inf), [0.0, 0.0]])
    hi = np.concatenate([b.upper for b in layout.bases] + [np.full(n, np.inf), [np.inf] * 2])
    lo[layout.theta] = hi[layout.theta] = 0.0  # the time origin: θ_1 = 0
    return lo, hi


def margin_plan(
    problem: ControlProblem, layout: Layout, phis: Sequence[sps.csr_array],
    zones: Sequence[ZoneSpec], seed: Plan,
) -> tuple[Status, str, Plan | None, float, int]:
    """Largest margin over plans with the zone orders of ``seed`` (Charnes–Cooper, §12)."""
    rows, _ = build_rows(problem, layout, seed, zones, np.zeros(0, dtype=np.intp), None,
                         with_points=False)
    const = rows.zone[:, [layout.t_col]].toarray().ravel()
    Z = _with_col(rows.zone, layout.t_col, -rows.zone_gap)
    J = layout.theta
    # Speed bounds as rows: w · lower <= y <= w · upper.
    eye = sps.eye_array(J, layout.n_cols, format="csr")
    lower = np.concatenate([b.lower for b in layout.bases])
    upper = np.concatenate([b.upper for b in layout.bases])
    w_lo = sps.csr_array((-lower, (np.arange(J), np.full(J, layout.t_col))), shape=eye.shape)
    fin = np.flatnonzero(np.isfinite(upper))
    w_hi = sps.csr_array((-upper[fin], (np.arange(fin.size), np.full(fin.size, layout.t_col))),
                         shape=(fin.size, layout.n_cols))
    idx = np.flatnonzero(counted_points(problem))
    cov = _with_col(_coverage_rows(problem, layout, phis, idx), layout.z_col,
                    -np.ones(idx.size))
    A = sps.csr_array(sps.vstack([_period_rows(layout, 0.0), sps.csr_array(Z), eye + w_lo,
                                  sps.csr_array(eye[fin]) + w_hi, sps.csr_array(cov)],
                                 format="csr"))
    n = len(layout.bases)
    lo = np.concatenate((np.ones(n), -const, np.zeros(J), np.full(fin.size, -np.inf),
                         problem.production[idx]))
    hi = np.concatenate((np.ones(n), np.full(const.size, np.inf), np.full(J, np.inf),
                         np.zeros(fin.size), np.full(idx.size, np.inf)))
    c_lo, c_hi = _col_bounds(layout)
    c_lo[:J], c_hi[:J] = 0.0, np.inf
    c_lo[layout.z_col] = -np.inf
    cost = np.zeros(layout.n_cols)
    cost[layout.z_col] = -1.0
    status, text, x, iters = _solve(LinearProgram(cost, c_lo, c_hi, A, lo, hi))
    if status is not Status.OPTIMAL or x[layout.t_col] <= 0:
        return status, text, None, float("nan"), iters
    return status, text, _plan_of(layout, x, float(x[layout.t_col])), float(x[layout.z_col]), iters


def fast_plan(
    problem: ControlProblem, layout: Layout, phis: Sequence[sps.csr_array],
    zones: Sequence[ZoneSpec], seed: Plan, min_margin: float,
) -> tuple[Status, str, Plan | None, float, int]:
    """Shortest common period with the zone orders of ``seed`` (robots as fast as the zones
    allow: close to constant maximum speed, a start plan for minmax)."""
    rows, _ = build_rows(problem, layout, seed, zones, np.zeros(0, dtype=np.intp), None,
                         with_points=False)
    mask = counted_points(problem)
    stab = np.flatnonzero(mask & (problem.production + min_margin > 0))
    cov = _with_col(_coverage_rows(problem, layout, phis, stab), layout.t_col,
                    -(problem.production[stab] + min_margin))
    A = sps.csr_array(sps.vstack([_period_rows(layout, 1.0), cov, rows.zone], format="csr"))
    n = len(layout.bases)
    lo = np.concatenate((np.zeros(n), np.zeros(stab.size), rows.zone_gap))
    hi = np.concatenate((np.zeros(n), np.full(stab.size + rows.zone.shape[0], np.inf)))
    c_lo, c_hi = _col_bounds(layout)
    c_hi[layout.z_col] = 0.0
    cost = np.zeros(layout.n_cols)
    cost[layout.t_col] = 1.0
    status, text, x, iters = _solve(LinearProgram(cost, c_lo, c_hi, A, lo, hi))
    if status is not Status.OPTIMAL:
        return status, text, None, float("nan"), iters
    return status, text, _plan_of(layout, x), float(x[layout.t_col]), iters


def minmax_plan(
    problem: ControlProblem, layout: Layout, phis: Sequence[sps.csr_array],
    zones: Sequence[ZoneSpec], ref: Plan, state: OrderState | None, min_margin: float,
) -> tuple[Status, str, Plan | None, float, OrderState, int, int]:
    """The minmax LP for the point and zone orders of ``ref`` (theory §12)."""
    mask = counted_points(problem)
    pts = np.flatnonzero(mask & (problem.production > 0))
    rows, new_state = build_rows(problem, layout, ref, zones, pts, state)
    stab = np.flatnonzero(mask & (problem.production + min_margin > 0))
    cov = _with_col(_coverage_rows(problem, layout, phis, stab), layout.t_col,
                    -(problem.production[stab] + min_margin))
    W = _with_col(rows.window, layout.z_col, -np.ones(rows.window.shape[0]), add=True)
    A = sps.csr_array(sps.vstack([_period_rows(layout, 1.0), sps.csr_array(cov), rows.order,
                                  rows.zone, sps.csr_array(W)], format="csr"))
    n = len(layout.bases)
    no, nz, nw = rows.order.shape[0], rows.zone.shape[0], W.shape[0]
    lo = np.concatenate((np.zeros(n), np.zeros(stab.size), np.zeros(no), rows.zone_gap,
                         np.full(nw, -np.inf)))
    hi = np.concatenate((np.zeros(n), np.full(stab.size + no + nz, np.inf), np.zeros(nw)))
    c_lo, c_hi = _col_bounds(layout)
    cost = np.zeros(layout.n_cols)
    cost[layout.z_col] = 1.0
    status, text, x, iters = _solve(LinearProgram(cost, c_lo, c_hi, A, lo, hi))
    if status is not Status.OPTIMAL:
        return status, text, None, float("nan"), new_state, rows.changed, iters
    return (status, text, _plan_of(layout, x), float(x[layout.z_col]), new_state, rows.changed,
            iters)


def verify_tol(problem: ControlProblem, T: float) -> float:
    """Peak agreement: HiGHS's 1e-7 feasibility on rows in seconds, times the largest rate."""
    scale = max(float(np.max(problem.production, initial=0.0)),
                max(float(np.max(r.consumption)) for r in problem.robots))
    return 1e-6 * scale * max(T, 1.0)
