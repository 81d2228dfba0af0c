"""Kalman variance speed control for several robots on a synchronised schedule (theory §9, §12).

With one common period ``T`` and fixed laps per period ``m_r``, every footprint event is a
time ``θ_r + A_r(s) α_r + (i/m_r + k) T`` (theory §12), linear in ``x = (α, θ, T)``, and the
field is ``T``-periodic. Each point's periodic steady-state peak is a smooth function of its
events' times wherever their cyclic order does not change, so the certified sequential LP of
§9 carries over: linearise every point's peak at the plan ``x⁰`` (complex-step derivatives of
the exact lap map in the stretch durations, chained through the event rows), solve

.. math::

    \\min_{x, z} z \\quad \\text{s.t.} \\quad P_q(x^0) + ∇P_q(x^0)^T (x - x^0) \\le z,
    \\quad m_r Λ_r α_r = T, \\quad \\text{zone rows} \\ge g,
    \\quad \\text{a trust region of relative size } Δ,

and accept the candidate only if the steady-state peak certified by the simulator
(:func:`persimon.sim.kalman_periodic_state`: the lap map's fixed point, then one exact period
from it that must return to it) falls; otherwise ``Δ`` halves. The zone rows are those of the
linear synchronised plan (:func:`persimon.controllers._sync_lp.build_rows`) for the zone orders
of the current plan, so every accepted plan is conflict-free; the start is the better
(certified on the Kalman field) of the linear field's synchronised minmax and margin plans.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from persimon._arrays import unique
from persimon.controllers._basis import build_basis
from persimon.controllers._highs import Status
from persimon.controllers._kalman import (
    KALMAN_OBJECTIVE,
    _cover_coeffs,
    _cover_step,
    _fixed_point,
)
from persimon.controllers._problem import ControlProblem
from persimon.controllers._solution import ConstantSpeedComparison, RobotSolution, Solution
from persimon.controllers._sync_lp import (
    Layout,
    Plan,
    ZoneSpec,
    arc_event_rows,
    build_rows,
    plan_vector,
)
from persimon.controllers._verify import counted_points, point_slack
from persimon.errors import InfeasibleError
from persimon.motion import SpeedProfile, Trajectory

if TYPE_CHECKING:
    import scipy.sparse as sps
else:
    from persimon._lazy import scipy_sparse as sps

__all__ = ["certify_kalman_plan", "solve_kalman_synchronised"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
_H = 1e-30  # complex step


def _cycle_peak(W: Any, info: Any, D: Any, level: IntArray) -> Any:
    """Steady-state peak of points whose lap is the stretches ``D (..., n, S)`` at ``level``.

    Stretch ``j`` lasts ``D[..., j]`` at ``level[:, j]`` covering robots (information
    ``level · info``). The lap map is the product of the stretch maps; its fixed point is the
    variance at the start of stretch 0, and the peak is the largest value at a stretch end
    (the variance is monotone on each stretch). Complex-safe (complex-step derivatives).
    """
    a = np.ones(D.shape[:-1], dtype=D.dtype)
    b = np.zeros_like(a)
    c = np.zeros_like(a)
    d = np.ones_like(a)
    S = D.shape[-1]
    Ij = [info * level[:, j] for j in range(S)]
    for j in range(S):
        p, q = _cover_coeffs(W, Ij[j], D[..., j])
        a, b, c, d = _cover_step(a, b, c, d, p, q)
    P = _fixed_point(a, b, c, d)
    best = P.real.copy()
    out = P.copy()
    for j in range(S):
        p, q = _cover_coeffs(W, Ij[j], D[..., j])
        P = (P + p) / (q * P + 1.0)
        take = P.real > best
        best = np.where(take, P.real, best)
        out = np.where(take, P, out)
    return out


class _Events:
    """Every footprint event of every robot and lap copy, and which points they belong to."""

    def __init__(self, problem: ControlProblem, layout: Layout, W: FloatArray):
        self.E, base, _ = arc_event_rows(problem, layout)
        self.layout = layout
        N = problem.n_points
        ins: list[list[int]] = [[] for _ in range(N)]
        outs: list[list[int]] = [[] for _ in range(N)]
        for r, rp in enumerate(problem.robots):
            ip = np.asarray(rp.arcs.indptr, dtype=np.intp)
            Kr, m = int(np.asarray(rp.arcs.start).size), layout.laps[r]
            for q in np.flatnonzero(np.diff(ip) > 0):
                for i in range(m):
                    idx = i * Kr + np.arange(ip[q], ip[q + 1])
                    ins[q] += list(base[r] + idx)
                    outs[q] += list(base[r] + Kr * m + idx)
        K = np.array([len(x) for x in ins])
        self.never = np.flatnonzero((K == 0) & (W > 0))
        self.served = np.flatnonzero((K > 0) & (W > 0))
        self.groups = []
        for k in unique(K[self.served]):
            pts = self.served[K[self.served] == k]
            self.groups.append((pts, np.array([ins[q] for q in pts], dtype=np.intp),
                                np.array([outs[q] for q in pts], dtype=np.intp)))
        self.W = W
        self.N = N

    def peaks(self, x: FloatArray, info: FloatArray, grad: bool = False
              ) -> tuple[FloatArray, sps.csr_array | None]:
        """Peak per point (0 unless served with ``W > 0``) and its gradient in ``x``."""
        lay = self.layout
        T = float(x[lay.t_col])
        vals = self.E @ x
        shift = -np.floor(vals / T)
        red = vals + shift * T
        peak = np.zeros(self.N)
        rr: list[IntArray] = []
        cc: list[IntArray] = []
        vv: list[FloatArray] = []
        tw = np.zeros(self.N)
        for pts, en, ex in self.groups:
            n, k = en.shape
            ids = np.concatenate((en, ex), axis=1)
            t = red[ids]
            step = np.concatenate((np.ones((n, k), np.intp), -np.ones((n, k), np.intp)), axis=1)
            # Exits before entries at equal times: a hand-over is never an uncovered instant.
            order = _row_order(t, step)
            ts = np.take_along_axis(t, order, axis=1)
            st = np.take_along_axis(step, order, axis=1)
            ids_s = np.take_along_axis(ids, order, axis=1)
            level0 = np.sum(red[ex] < red[en], axis=1)  # intervals wrapping through t = 0
            level = np.maximum(level0[:, None] + np.cumsum(st, axis=1), 0)
            D = np.diff(np.concatenate((ts, ts[:, :1] + T), axis=1), axis=1)
            Wp, Ip = self.W[pts], info[pts]
            if not grad:
                peak[pts] = _cycle_peak(Wp, Ip, D, level).real
                continue
            S = D.shape[1]
            batch = np.repeat(D[None].astype(np.complex128), S + 1, axis=0)
            for j in range(S):
                batch[j + 1, :, j] += 1j * _H
            val = _cycle_peak(Wp, Ip, batch, level)
            peak[pts] = val[0].real
            dD = (val[1:].imag / _H).T  # (n, S): ∂peak/∂duration_j
            # duration_j = ts_{j+1} - ts_j (the last one wraps: ts_0 + T - ts_{S-1}).
            g = np.roll(dD, 1, axis=1) - dD
            tw[pts] += dD[:, -1]
            rr.append(np.repeat(pts, S))
            cc.append(ids_s.ravel())
            vv.append(g.ravel())
        if not grad:
            return peak, None
        if rr:
            G = sps.csr_array((np.concatenate(vv), (np.concatenate(rr), np.concatenate(cc))),
                              shape=(self.N, self.E.shape[0]))
        else:
            G = sps.csr_array((self.N, self.E.shape[0]))
        # Reduced times are E x + shift T: the shifts add to the T column.
        Ered = sps.csr_array(self.E + sps.csr_array(
            (shift, (np.arange(shift.size), np.full(shift.size, lay.t_col))), shape=self.E.shape))
        J = sps.csr_array(G @ Ered)
        J = sps.csr_array(J + sps.csr_array((tw, (np.arange(self.N), np.full(self.N, lay.t_col))),
                                            shape=J.shape))
        return peak, J


def _row_order(t: FloatArray, step: IntArray) -> IntArray:
    """Per row, the event order by time, exits first at equal times."""
    key = np.argsort(step, axis=1, kind="stable")  # exits (-1) first
    t2 = np.take_along_axis(t, key, axis=1)
    o = np.argsort(t2, axis=1, kind="stable")
    return np.take_along_axis(key, o, axis=1)


def _exact_period(layout: Layout, alphas: Sequence[FloatArray]) -> tuple[tuple[FloatArray, ...],
                                                                          float]:
    """Slowness scaled up so that every ``m_r Λ_r α_r`` equals the longest one exactly.

    The LP holds the period rows to its tolerance only; the periodic state needs them exact.
    Scaling up keeps every ``α ≥ 1/v_max``; cells pushed past ``1/v_min`` (by the solver's
    tolerance at most) are clipped and the rest scaled again.
    """
    T = max(m * float(b.Lambda @ a) for m, b, a in zip(layout.laps, layout.bases, alphas,
                                                       strict=True))
    out = []
    for m, b, a in zip(layout.laps, layout.bases, alphas, strict=True):
        a = np.asarray(a, dtype=np.float64).copy()
        for _ in range(3):
            free = a < b.upper
            need = T / m - float(b.Lambda[~free] @ a[~free])
            have = float(b.Lambda[free] @ a[free])
            if have <= 0:
                break
            a[free] *= need / have
            a = np.minimum(a, b.upper)
        out.append(a)
    return tuple(out), T


def _starts(layout: Layout, profiles: Sequence[SpeedProfile], thetas: FloatArray) -> FloatArray:
    """Arc length of each robot at ``t = 0`` (its passage through 0 is at ``θ_r``)."""
    return np.array([float(pr.position_after(float((-th) % pr.period), 0.0)) % pr.length
                     for pr, th in zip(profiles, thetas, strict=True)])


def certify_kalman_plan(
    problem: ControlProblem, layout: Layout, plan: Plan, W: FloatArray, V: FloatArray
) -> tuple[tuple[SpeedProfile, ...], FloatArray, FloatArray]:
    """Profiles, start arc lengths (m) and the certified steady-state peak of each point.

    The simulator's own periodic computation (:func:`persimon.sim.kalman_periodic_state`) on
    the rendered profiles, not the SLP's lap map.
    """
    from persimon.sim import kalman_periodic_state

    profiles = tuple(b.render(a) for b, a in zip(layout.bases, plan.alphas, strict=True))
    starts = _starts(layout, profiles, plan.thetas)
    T = plan.period
    trajs = [Trajectory.from_profile(pr, s0, 1.5 * T) for pr, s0 in zip(profiles, starts,
                                                                       strict=True)]
    _, res = kalman_periodic_state([r.arcs for r in problem.robots], trajs, T,
                                   process_noise=W, measurement_noise=V, samples=2)
    return profiles, starts, np.asarray(res.peak_per_point)


def _plan_from(layout: Layout, sol: Solution) -> Plan | None:
    """The synchronised plan of a solution (slowness, phases from its starts, period)."""
    alphas = []
    for b, rs in zip(layout.bases, sol.robots, strict=True):
        a = (np.asarray(rs.coefficients, dtype=np.float64) if rs.coefficients is not None
             else 1.0 / np.asarray(rs.profile.speed, dtype=np.float64))
        if a.size != b.size:
            return None
        alphas.append(np.clip(a, b.lower, b.upper))
    al, T = _exact_period(layout, alphas)
    th = np.array([-float(b.render(a).time_to(np.array([rs.start or 0.0]))[0])
                   for b, a, rs in zip(layout.bases, al, sol.robots, strict=True)])
    return Plan(al, th - th[0], T)


def _period_rows(layout: Layout) -> sps.csr_array:
    """``m_r Λ_r α_r − T = 0`` per robot."""
    rows, cols, vals = [], [], []
    for r, (o, b, m) in enumerate(zip(layout.offsets, layout.bases, layout.laps, strict=True)):
        rows += [r] * b.size + [r]
        cols += [*range(o, o + b.size), layout.t_col]
        vals += [*(m * b.Lambda), -1.0]
    return sps.csr_array((vals, (rows, cols)), shape=(len(layout.bases), layout.n_cols))


def _step(layout: Layout, ev: _Events, info: FloatArray, problem: ControlProblem,
          zones: Sequence[ZoneSpec], plan: Plan, delta: float) -> Plan | None:
    """One trust-region LP on the linearised peaks; ``None`` if HiGHS finds no step."""
    x0 = plan_vector(layout, plan)
    pk, J = ev.peaks(x0, info, grad=True)
    assert J is not None
    Jm = sps.csr_array(J[ev.served])
    zc = layout.z_col
    A_pk = sps.csr_array(Jm + sps.csr_array(
        (-np.ones(ev.served.size), (np.arange(ev.served.size), np.full(ev.served.size, zc))),
        shape=Jm.shape))
    b_pk = Jm @ x0 - pk[ev.served]
    blocks, rhs = [A_pk], [b_pk]
    if zones:
        rows, _ = build_rows(problem, layout, plan, zones, np.zeros(0, dtype=np.intp), None,
                             with_points=False)
        blocks.append(sps.csr_array(-rows.zone))
        rhs.append(-rows.zone_gap)
    n = len(layout.bases)
    T0 = plan.period
    lo = np.full(layout.n_cols, -np.inf)
    hi = np.full(layout.n_cols, np.inf)
    for o, b, a in zip(layout.offsets, layout.bases, plan.alphas, strict=True):
        lo[o : o + b.size] = np.maximum(b.lower, a * (1 - delta))
        hi[o : o + b.size] = np.minimum(b.upper, a * (1 + delta))
    lo[layout.theta : layout.theta + n] = plan.thetas - delta * T0
    hi[layout.theta : layout.theta + n] = plan.thetas + delta * T0
    lo[layout.theta] = hi[layout.theta] = 0.0  # the time origin: θ_1 = 0
    lo[layout.t_col], hi[layout.t_col] = (1 - delta) * T0, (1 + delta) * T0
    cost = np.zeros(layout.n_cols)
    cost[zc] = 1.0
    from scipy.optimize import linprog  # ~0.1 s to import: only this SLP needs it

    res = linprog(cost, A_ub=sps.vstack(blocks, format="csr"), b_ub=np.concatenate(rhs),
                  A_eq=_period_rows(layout), b_eq=np.zeros(n),
                  bounds=list(zip(lo, hi, strict=True)), method="highs")
    if res.status != 0:
        return None
    x = np.asarray(res.x)
    alphas = [np.clip(x[o : o + b.size], b.lower, b.upper)
              for o, b in zip(layout.offsets, layout.bases, strict=True)]
    al, T = _exact_period(layout, alphas)
    return Plan(al, x[layout.theta : layout.theta + n], T)


def _linear_starts(problem: ControlProblem, zones: Sequence[Any],
                   gap: float | Mapping[tuple[str, str], float], laps: Sequence[int | None] | None,
                   time_limit: float, seeds: int, zone_options: Mapping[str, Any]
                   ) -> dict[str, Solution]:
    """The linear field's synchronised plans (minmax where anything is produced, margin)."""
    from persimon.controllers._synchronised import solve_synchronised

    out = {}
    objectives = (["minmax"] if np.any(problem.production > 0) else []) + ["margin"]
    for obj in objectives:
        try:
            sol = solve_synchronised(problem, obj, zones=zones, gap=gap, laps=laps,
                                     time_limit=time_limit, seeds=seeds, **zone_options)
        except InfeasibleError:
            continue
        if sol.status is Status.OPTIMAL or (obj == "margin" and sol.status is Status.INFEASIBLE
                                           and sol.period is not None):
            out[f"linear_{obj}_controller"] = sol
    return out


def solve_kalman_synchronised(
    problem: ControlProblem,
    process_noise: FloatArray,
    measurement_noise: FloatArray,
    *,
    zones: Sequence[Any] = (),
    gap: float | Mapping[tuple[str, str], float] = 0.0,
    laps: Sequence[int | None] | None = None,
    max_iterations: int = 60,
    time_limit: float = 60.0,
    seeds: int = 4,
    brake: Mapping[str, float] | None = None,
    braking: Any = None,
) -> Solution:
    """Synchronised speeds and phases minimising the certified steady-state variance peak.

    Starts from the linear field's synchronised plans (theory §12), certified on the Kalman
    field, keeps their laps per period and zone orders, and runs the certified SLP of the
    module docstring. ``predicted_max_field`` is the certified steady-state variance peak;
    ``stats["start_peaks"]`` the linear plans' peaks on the Kalman field, ``peak_history``
    the certified peak at every accepted step (never rising). ``time_limit`` (s) bounds
    each linear start search (``seeds`` start plans each, as in
    :func:`persimon.controllers._synchronised.solve_synchronised`) and, once more, the SLP.
    ``brake`` (m per robot: where a zone occupancy starts before the stop point) goes to
    :func:`~persimon.controllers._synchronised.zone_specs` and ``solve_synchronised`` alike
    (the same occupancies for the start plans and the SLP's zone rows); ``braking``
    (:func:`persimon.avoidance.braking_of`) to the supervisor of the final check. Acceleration
    limits are not planned for: the plan is a cell profile (as for one robot).

    Raises
    ------
    InfeasibleError
        A point with process noise > 0 that no robot covers, or no conflict-free
        synchronised plan within the speed limits.
    """
    t0 = time.perf_counter()
    W = np.broadcast_to(np.asarray(process_noise, dtype=np.float64), (problem.n_points,)).copy()
    V = np.broadcast_to(np.asarray(measurement_noise, dtype=np.float64),
                        (problem.n_points,)).copy()
    info = 1.0 / V
    from persimon.controllers._synchronised import zone_specs

    # Cell profiles: the variance objective does not plan acceleration ramps (yet).
    problem = dataclasses.replace(problem, robots=tuple(
        dataclasses.replace(r, max_accel=None, max_decel=None) for r in problem.robots))
    specs = zone_specs(problem, zones, gap, brake)
    bases = tuple(build_basis(r) for r in problem.robots)
    starts_lin = _linear_starts(problem, zones, gap, laps, time_limit, seeds,
                                {"brake": brake, "braking": braking})
    if not starts_lin:
        msg = ("no conflict-free synchronised plan within the speed limits to start the "
               "variance SLP from (see solve --schedule synchronised)")
        raise InfeasibleError(msg)
    scores: dict[str, float] = {}
    best_plan: tuple[Plan, Layout] | None = None
    best = np.inf
    ev_cache: dict[tuple[int, ...], _Events] = {}
    for name, sol in starts_lin.items():
        m = tuple(int(r.laps_per_period or 1) for r in sol.robots)
        layout = Layout.of(bases, m)
        if m not in ev_cache:
            ev_cache[m] = _Events(problem, layout, W)
        ev = ev_cache[m]
        if ev.never.size:
            names = ", ".join(problem.point_label(int(j)) for j in ev.never[:5])
            msg = (f"{names} {'is' if ev.never.size == 1 else 'are'} never covered by any robot "
                   "but ha" + ("s" if ev.never.size == 1 else "ve") + " process noise > 0: the "
                   "variance there grows without bound whatever the speeds; move the paths or "
                   "enlarge the footprints")
            raise InfeasibleError(msg)
        plan = _plan_from(layout, sol)
        if plan is None:
            continue
        score = float(np.max(certify_kalman_plan(problem, layout, plan, W, V)[2], initial=0.0))
        scores[name] = score
        if score < best:
            best, best_plan = score, (plan, layout)
    if best_plan is None:
        msg = "the linear synchronised plans do not match the robots' bases"
        raise InfeasibleError(msg)
    plan, layout = best_plan
    first = min(scores, key=lambda k: scores[k])
    ev = ev_cache[layout.laps]
    history = [best]
    delta = 0.25
    accepted = rejected = 0
    deadline = time.perf_counter() + time_limit
    for _ in range(max_iterations):
        if delta < 1e-6 or time.perf_counter() > deadline:
            break
        cand = _step(layout, ev, info, problem, specs, plan, delta)
        if cand is None:
            delta /= 2
            rejected += 1
            continue
        score = float(np.max(certify_kalman_plan(problem, layout, cand, W, V)[2], initial=0.0))
        if score < best * (1 - 1e-12):
            plan, best = cand, score
            history.append(best)
            accepted += 1
            delta = min(0.5, delta * 1.5)
        else:
            delta /= 2
            rejected += 1
    profiles, s0, per_point = certify_kalman_plan(problem, layout, plan, W, V)
    return _solution(problem, layout, plan, profiles, s0, per_point, zones, braking, W, V, {
        "field": "kalman", "schedule": "synchronised", "start": first, "start_peaks": scores,
        "peak_history": history, "accepted_steps": accepted, "rejected_steps": rejected,
        "laps_per_period": list(layout.laps), "zones": len(specs),
        "seconds": time.perf_counter() - t0, "basis_sizes": [b.size for b in bases],
    })


def _solution(problem: ControlProblem, layout: Layout, plan: Plan,
              profiles: Sequence[SpeedProfile], s0: FloatArray, per_point: FloatArray,
              zones: Sequence[Any], braking: Any, W: FloatArray, V: FloatArray,
              stats: dict[str, Any]) -> Solution:
    slack = point_slack(problem, list(profiles))
    mask = counted_points(problem)
    margin = float(np.min(slack[mask])) if mask.any() else float("inf")
    peak = float(np.max(per_point, initial=0.0))
    binding = np.flatnonzero(per_point >= peak * (1 - 1e-9))
    robots = []
    for r, b, a, prof, s, mr in zip(problem.robots, layout.bases, plan.alphas, profiles, s0,
                                    layout.laps, strict=True):
        info = {"kind": r.basis, "count": b.size, "degree": b.degree,
                "merge_tolerance": r.merge_tolerance}
        coef, knots = (None, None) if b.is_cells else (a, b.knots)
        robots.append(RobotSolution(r.name, r.length, prof, prof.period, info, coef, knots,
                                    start=float(s), laps_per_period=int(mr)))
    stops = _stops(problem, profiles, s0, plan.period, zones, braking)
    stats["supervised_stop_seconds"] = stops
    status = Status.OPTIMAL
    message = (f"certified steady-state variance peak {peak:.6g} after "
               f"{stats['accepted_steps']} accepted steps (synchronised, started from "
               f"{stats['start'].replace('_', ' ')}: {stats['start_peaks'][stats['start']]:.6g})")
    if any(v > 0 for v in stops.values()):
        status = Status.ERROR
        message = ("verification failed: the stop-and-go supervisor stops robots on the "
                   "synchronised variance plan, so its zone rows do not hold")
    vmax = [SpeedProfile(r.limit_breakpoints, r.v_max) for r in problem.robots]
    cs_slack = point_slack(problem, vmax)
    constant = ConstantSpeedComparison(
        float(np.min(cs_slack[mask])) if mask.any() else float("inf"), None,
        np.array([p.period for p in vmax]))
    return Solution(
        KALMAN_OBJECTIVE, status, margin, peak, tuple(robots), slack, binding, constant,
        message, (), peak, 0.0, stats, schedule="synchronised", period=plan.period,
    )


def _stops(problem: ControlProblem, profiles: Sequence[SpeedProfile], s0: FloatArray,
           period: float, zones: Sequence[Any], braking: Any) -> dict[str, float]:
    """Stop time (s) per robot under the stop-and-go supervisor over two periods (a check;
    with ``braking`` it asks at the braking point, as ``supervise`` and the runtime do)."""
    names = [r.name for r in problem.robots]
    if not zones:
        return dict.fromkeys(names, 0.0)
    from persimon.avoidance import Supervisor

    run = Supervisor(zones, braking=braking).run(names, list(profiles), [float(s) for s in s0],
                                                 2.0 * period)
    return {n: run.stop_time(n) for n in names}
