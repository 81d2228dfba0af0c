"""The ``synchronised`` schedule: one common period, optimised phases (theory §12).

``solve_synchronised`` reads the event orders of a start plan, solves the LP of
:mod:`persimon.controllers._sync_lp` for those orders, certifies the plan's peak by exact
simulation of one period from the periodic steady state, re-reads the orders and repeats
while the certified peak falls (a step that raises it is never accepted).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from persimon.controllers._accel import accel_limited, cell_limits
from persimon.controllers._basis import build_basis
from persimon.controllers._highs import Status
from persimon.controllers._laps import lap_candidates
from persimon.controllers._problem import ControlProblem
from persimon.controllers._solution import ConstantSpeedComparison, RobotSolution, Solution
from persimon.controllers._sync_drivable import make_drivable
from persimon.controllers._sync_lp import Layout, OrderState, Plan, ZoneSpec
from persimon.controllers._sync_programs import (
    certify,
    fast_plan,
    margin_plan,
    minmax_plan,
    phase_seed,
    seed_plan,
    verify_tol,
)
from persimon.controllers._verify import counted_points, point_slack
from persimon.errors import InfeasibleError, InputError
from persimon.motion import DrivableProfile, SpeedProfile

__all__ = ["NotDrivableError", "SyncOutcome", "certify", "solve_synchronised", "zone_specs"]

FloatArray = NDArray[np.float64]

#: A step must lower the certified peak by this much (relative) to count as progress.
PROGRESS = 1e-6
#: Vectors of laps per period tried by the margin objective when the scenario does not fix them.
LAP_CANDIDATES = 3
#: Vectors of laps per period screened by the minmax objective (shortest-period plan each).
LAP_SCREEN = 12
#: Screened lap vectors that get the multi-start over phases.
LAP_FULL = 2
#: Spread phase vectors tried per lap vector, beside the greedy seeds.
PHASE_STARTS = 8
#: Distinct start plans the minmax iteration is run from.
RUNS = 3
#: Largest number of zone-order moves tried per lap vector.
MAX_SWAPS = 8
#: Plans made drivable under acceleration limits, each with a wider zone gap than the last.
DRIVABLE_ATTEMPTS = 3
#: Largest number of LP solves of one minmax run.
MAX_LPS = 30


def zone_specs(
    problem: ControlProblem, zones: Sequence[Any], gap: float | Mapping[tuple[str, str], float],
    brake: Mapping[str, float] | None = None,
) -> tuple[ZoneSpec, ...]:
    """Zones of :func:`persimon.avoidance.find_zones` as occupancy stretches (request to exit).

    Stop-and-go asks for a zone at the braking point ``D' = v²/(2d)`` before the stop point,
    clamped to the robot's previous exit (``_supervisor._room``). ``brake[name]`` (m) bounds
    ``D'`` from above (``v_max²/(2d)``), so the occupancy starts there, clamped the same way:
    at or before the point where the supervisor and the runtime ask, whatever the plan's
    speeds (theory §12). Without ``brake`` the occupancy starts at the stop point.
    """
    index = {r.name: k for k, r in enumerate(problem.robots)}
    exits: dict[str, list[float]] = {}
    for z in zones:
        for m in z.members:
            exits.setdefault(m.name, []).append(float(m.exit))
    out = []
    for z in zones:
        robots, st, en = [], [], []
        for m in z.members:
            if m.name not in index:
                msg = f"zone {z.id} names robot {m.name!r}, which is not in the problem"
                raise InputError(msg)
            k = index[m.name]
            L = problem.robots[k].length
            stop = float(m.stop)
            room = min(((stop - e) % L for e in exits[m.name]), default=math.inf)
            ask = min(float((brake or {}).get(m.name, 0.0)), room)
            s0 = (stop - ask) % L
            pre = ask + (float(m.entry) - stop) % L
            robots.append(k)
            st.append(s0)
            en.append(s0 + pre + float(m.exit) - float(m.entry))
        gaps: dict[tuple[int, int], float] = {}
        for a in robots:
            for b in robots:
                if a < b:
                    na, nb = problem.robots[a].name, problem.robots[b].name
                    g = (
                        float(gap)
                        if not isinstance(gap, Mapping)
                        else float(gap.get((na, nb), gap.get((nb, na), 0.0)))
                    )
                    gaps[(a, b)] = g
        out.append(ZoneSpec(int(z.id), tuple(robots), tuple(st), tuple(en), gaps))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class SyncOutcome:
    """A certified synchronised plan."""

    plan: Plan
    profiles: tuple[SpeedProfile | DrivableProfile, ...]
    starts: FloatArray
    peak: float
    lp_value: float




def solve_synchronised(
    problem: ControlProblem,
    objective: str,
    *,
    zones: Sequence[Any] = (),
    gap: float | Mapping[tuple[str, str], float] = 0.0,
    laps: Sequence[int | None] | None = None,
    min_margin: float = 0.0,
    constant: ConstantSpeedComparison | None = None,
    seeds: int = 4,
    time_limit: float = 120.0,
    brake: Mapping[str, float] | None = None,
    braking: Any = None,
) -> Solution:
    """Synchronised plan for ``objective`` ("minmax" or "margin"), certified (theory §12).

    ``brake`` (m per robot name): the longest braking distance before a stop point, where
    stop-and-go asks for a zone (:func:`zone_specs`); ``braking``: the limits the final
    supervised check uses (``persimon.avoidance.braking_of``; None: instant stops).

    ``time_limit`` (s) bounds the search: once it has passed, no further start plan, lap
    vector or LP step is begun (the first start plan is always carried through one LP step),
    and the best certified plan so far is returned (``stats["time_limited"]``).

    Raises
    ------
    InfeasibleError
        No common period fits the speed limits.
    """
    t0 = time.perf_counter()
    deadline = t0 + float(time_limit)
    candidates = lap_candidates(problem, laps, LAP_SCREEN)
    bases = tuple(build_basis(r) for r in problem.robots)
    phis = [b.phi(r.arcs) for b, r in zip(bases, problem.robots, strict=True)]
    history: list[dict[str, Any]] = []
    limited = accel_limited(problem)
    extra = 0.0
    floor = min_margin
    for attempt in range(DRIVABLE_ATTEMPTS if limited else 1):
        specs = zone_specs(problem, zones, _widened(gap, extra), brake)
        try:
            if objective == "minmax":
                best = _minmax_search(problem, bases, phis, specs, candidates, floor, seeds,
                                      history, deadline)
            else:
                best = _margin_search(problem, bases, phis, specs, candidates[:LAP_CANDIDATES],
                                      seeds, history, deadline)
        except InfeasibleError as e:
            if attempt == 0:
                raise
            # The wider gap or higher margin floor a drivable plan needed does not fit.
            raise NotDrivableError(str(e)) from e
        if not limited or all(b.size == 1 for b in bases):
            break
        # Acceleration limits: drive the cells with their ramps on one common period and
        # check the result from scratch (_sync_drivable); a shifted zone passage widens the
        # gap by twice the largest shift and plans again.
        dp = make_drivable(problem, best[1], best[0].plan, specs)
        if dp is None:
            history.append({"stage": "drivable", "attempt": attempt, "status": "no period"})
            raise NotDrivableError("no common period for the drivable motions")
        out = SyncOutcome(dp.plan, dp.motions, dp.starts, dp.peak, dp.peak)
        stops = _supervised_stops(problem, out, zones, braking)
        mask = counted_points(problem)
        slack = point_slack(problem, list(dp.motions))
        margin = float(np.min(slack[mask])) if mask.any() else math.inf
        history.append({"stage": "drivable", "attempt": attempt, "gap_added": extra,
                        "margin_floor": floor, "peak": dp.peak, "drift": dp.drift,
                        "margin": margin, "stop_seconds": float(sum(stops.values()))})
        # The peak certificate needs a net loss per period at every point (margin >= 0).
        short = (min_margin if objective == "minmax" else 0.0) - margin
        tol = verify_tol(problem, 1.0)
        if short <= tol and not any(v > 0 for v in stops.values()):
            return _solution(problem, objective, best[1], out, specs, min_margin, constant,
                             history, time.perf_counter() - t0, stops, "drivable")
        if short > tol:
            floor += 2.0 * short
        if any(v > 0 for v in stops.values()):
            extra += 2.0 * dp.drift + 1e-3 * dp.plan.period
    else:
        raise NotDrivableError("the drivable motions still meet in a zone")
    stops = _supervised_stops(problem, best[0], zones, braking)
    return _solution(problem, objective, best[1], best[0], specs, min_margin, constant, history,
                     time.perf_counter() - t0, stops, "constant" if limited else "")


class NotDrivableError(InfeasibleError):
    """The cell plan could not be made drivable (``_schedule`` then tries constant speeds)."""


def _widened(gap: float | Mapping[tuple[str, str], float], extra: float
             ) -> float | Mapping[tuple[str, str], float]:
    if not extra:
        return gap
    if isinstance(gap, Mapping):
        return {k: float(v) + extra for k, v in gap.items()}
    return float(gap) + extra


def _no_plan(specs: Sequence[ZoneSpec], laps: Sequence[int]) -> InfeasibleError:
    names = ", ".join(f"{z.id}" for z in specs) or "none"
    msg = (
        "no conflict-free synchronised plan found within the speed limits (zones "
        f"{names}; laps per period {list(laps)}): the zone occupancies do not fit "
        "one common period; use --schedule independent with --avoid-collisions"
    )
    return InfeasibleError(msg)


def _margin_search(
    problem: ControlProblem, bases: Sequence[Any], phis: Sequence[sps.csr_array],
    specs: Sequence[ZoneSpec], candidates: Sequence[tuple[int, ...]], seeds: int,
    history: list[dict[str, Any]], deadline: float,
) -> tuple[SyncOutcome, Layout]:
    """The widest margin over the seeds' zone orders, for every lap vector (theory §12)."""
    best: tuple[SyncOutcome, Layout] | None = None
    failure = ""
    for m in candidates:
        if best is not None and time.perf_counter() > deadline:
            history.append({"stage": "time-limit"})
            break
        layout = Layout.of(bases, m)
        history.append({"stage": "laps", "laps_per_period": list(m)})
        start_plans: list[tuple[float, Plan]] = []
        for k in range(seeds):
            if start_plans and time.perf_counter() > deadline:
                history.append({"stage": "time-limit"})
                break
            sd = seed_plan(layout, specs, k)
            _, _, plan, B, iters = margin_plan(problem, layout, phis, specs, sd)
            if plan is not None:
                start_plans.append((B, plan))
                history.append({"stage": "start", "seed": k, "margin": B,
                                "lp_iterations": iters})
        if not start_plans:
            failure = str(_no_plan(specs, m))
            continue
        B, plan = max(start_plans, key=lambda bp: bp[0])
        profiles, starts, peak = certify(problem, layout, plan)
        if best is None or best[0].lp_value < B:
            best = (SyncOutcome(plan, profiles, starts, peak, B), layout)
    if best is None:
        raise InfeasibleError(failure)
    return best


def _margin_msg(min_margin: float) -> str:
    return (
        f"no synchronised plan keeps the stability margin >= {min_margin:g} field units/s "
        "(--min-margin) with conflict-free zones; lower --min-margin"
    )


def _minmax_search(
    problem: ControlProblem, bases: Sequence[Any], phis: Sequence[sps.csr_array],
    specs: Sequence[ZoneSpec], candidates: Sequence[tuple[int, ...]], min_margin: float,
    seeds: int, history: list[dict[str, Any]], deadline: float,
) -> tuple[SyncOutcome, Layout]:
    """Multi-start local search for the lowest certified peak (theory §12, "Iteration").

    1. *Screen* every candidate lap vector: the shortest-period plan for the zone orders of the
       greedy seed, certified. 2. *Multi-start over phases* on the :data:`LAP_FULL` best lap
       vectors: the other greedy seeds and :data:`PHASE_STARTS` spread phase vectors, each
       made conflict-free by the shortest-period LP and certified. 3. The minmax iteration
       from the :data:`RUNS` best distinct start plans. 4. Zone-order moves on the best.
       Every plan compared is certified by exact simulation; the result is the lowest
       certified peak met.
    """
    starts: list[tuple[float, int, Layout, Plan]] = []
    for i, m in enumerate(candidates):
        if starts and time.perf_counter() > deadline:
            history.append({"stage": "time-limit"})
            break
        layout = Layout.of(bases, m)
        plan, pk = _fast_start(problem, layout, phis, specs, seed_plan(layout, specs, 0),
                               min_margin)
        history.append({"stage": "screen", "laps_per_period": list(m), "peak": pk})
        if plan is not None:
            starts.append((pk, i, layout, plan))
    if not starts:
        layout = Layout.of(bases, candidates[0])
        alone, _ = _fast_start(problem, layout, phis, (), seed_plan(layout, (), 0), min_margin)
        if alone is None:
            # Not the zones: the coverage rows alone (margin >= min_margin) cannot be met.
            raise InfeasibleError(_margin_msg(min_margin))
        raise _no_plan(specs, candidates[0])
    starts.sort(key=_rank)
    for _, i, layout, _ in list(starts[:LAP_FULL]):
        for k in range(1, seeds + PHASE_STARTS):
            if time.perf_counter() > deadline:
                break
            sd = (seed_plan(layout, specs, k) if k < seeds
                  else phase_seed(layout, k - seeds, PHASE_STARTS))
            plan, pk = _fast_start(problem, layout, phis, specs, sd, min_margin)
            history.append({"stage": "start-fast", "laps_per_period": list(layout.laps),
                            "seed": k, "peak": pk})
            if plan is not None:
                starts.append((pk, i, layout, plan))
    starts.sort(key=_rank)
    best: tuple[SyncOutcome, Layout] | None = None
    tried: set[tuple[int, float]] = set()
    for pk, i, layout, plan in starts:
        if best is not None and (len(tried) >= RUNS or time.perf_counter() > deadline):
            break
        # Distinct starts only: seeds often agree (same lap vector, same certified peak).
        tag = (i, float(f"{pk:.9g}"))
        if tag in tried:
            continue
        tried.add(tag)
        history.append({"stage": "laps", "laps_per_period": list(layout.laps)})
        out = _minmax_run(problem, layout, phis, specs, plan, min_margin, history, deadline)
        if out is not None and (best is None or out.peak < best[0].peak * (1 - PROGRESS)):
            best = (out, layout)
    if best is None:
        raise InfeasibleError(_margin_msg(min_margin))
    layout = best[1]
    return _swap_moves(problem, layout, phis, specs, best[0], min_margin, history,
                       deadline), layout


def _rank(start: tuple[float, int, Layout, Plan]) -> tuple[float, int]:
    """Certified peak to 9 significant digits (ties are rounding), then the lap vector's rank
    (fewer laps, fewer rows)."""
    return float(f"{start[0]:.9g}"), start[1]


def _fast_start(
    problem: ControlProblem, layout: Layout, phis: Sequence[sps.csr_array],
    specs: Sequence[ZoneSpec], seed: Plan, min_margin: float,
) -> tuple[Plan | None, float]:
    """The shortest-period conflict-free plan for the zone orders of ``seed``, certified."""
    _, _, plan, _, _ = fast_plan(problem, layout, phis, specs, seed, min_margin)
    if plan is None:
        return None, float("nan")
    return plan, certify(problem, layout, plan)[2]


def _occupancies(layout: Layout, plan: Plan, z: ZoneSpec) -> list[tuple[int, float, float]]:
    """(robot, start, end) of every occupancy of zone ``z`` in ``plan``, start in [0, T)."""
    out = []
    T = plan.period
    for r, s0, s1 in zip(z.robots, z.start, z.end, strict=True):
        b, a, m = layout.bases[r], plan.alphas[r], layout.laps[r]
        t0 = float(plan.thetas[r]) + float((b.integrate([0.0], [s0]) @ a)[0])
        d = float((b.integrate([s0], [s1]) @ a)[0])
        for i in range(m):
            st = (t0 + i * T / m) % T
            out.append((r, st, st + d))
    return sorted(out, key=lambda o: o[1])


def _swap_moves(
    problem: ControlProblem, layout: Layout, phis: Sequence[sps.csr_array],
    specs: Sequence[ZoneSpec], best: SyncOutcome, min_margin: float,
    history: list[dict[str, Any]], deadline: float,
) -> SyncOutcome:
    """Zone-order moves (theory §12, step 4): let one robot pass its successor in a zone.

    For every zone and every pair of neighbouring occupancies of different robots, shift the
    first robot's phase to just after the second's exit, rebuild a start plan for the new
    orders (shortest period) and iterate; a move is kept only if its certified peak is lower.
    First improvement, repeated until no move helps, :data:`MAX_SWAPS` moves are tried, or time
    is up.
    """
    tried = 0
    improved = True
    while improved and tried < MAX_SWAPS:
        improved = False
        T = best.plan.period
        moves = []
        for z in specs:
            occ = _occupancies(layout, best.plan, z)
            for k in range(len(occ)):
                (ra, sa, _), (rb, sb, eb) = occ[k], occ[(k + 1) % len(occ)]
                if ra != rb:
                    end_b = eb if sb >= sa else eb + T
                    g = z.gap[(min(ra, rb), max(ra, rb))]
                    moves.append((ra, end_b + g - sa))
        for r, delta in moves:
            if tried >= MAX_SWAPS or time.perf_counter() > deadline:
                return best
            tried += 1
            th = best.plan.thetas.copy()
            th[r] += delta
            th -= th[0]
            cand = Plan(best.plan.alphas, th, T)
            _, _, start, _, _ = fast_plan(problem, layout, phis, specs, cand, min_margin)
            if start is None:
                history.append({"stage": "swap", "robot": r, "status": "infeasible"})
                continue
            out = _minmax_run(problem, layout, phis, specs, start, min_margin, history, deadline)
            history.append({"stage": "swap", "robot": r,
                            "peak": None if out is None else out.peak})
            if out is not None and out.peak < best.peak * (1 - PROGRESS):
                best = out
                improved = True
                break
    return best


def _supervised_stops(problem: ControlProblem, out: SyncOutcome, zones: Sequence[Any],
                      braking: Any = None) -> dict[str, float]:
    """Stop time (s) per robot when the stop-and-go supervisor runs the plan for 2 periods.

    An independent check of the zone rows: a conflict-free plan is never stopped. With
    ``braking`` (:func:`persimon.avoidance.braking_of`) the supervisor asks at the braking
    point, as ``supervise`` and the runtime do.
    """
    if not zones:
        return {r.name: 0.0 for r in problem.robots}
    from persimon.avoidance import Supervisor

    names = [r.name for r in problem.robots]
    motions: list[Any] = list(out.profiles)  # cell profiles or drivable motions
    run = Supervisor(zones, braking=braking).run(
        names, motions, [float(s) for s in out.starts], 2.0 * out.plan.period)
    return {n: run.stop_time(n) for n in names}


def _minmax_run(
    problem: ControlProblem, layout: Layout, phis: Sequence[sps.csr_array],
    specs: Sequence[ZoneSpec], start: Plan, min_margin: float, history: list[dict[str, Any]],
    deadline: float,
) -> SyncOutcome | None:
    """Iterate orders → LP → certify from ``start`` while the certified peak falls."""
    profiles, starts, peak = certify(problem, layout, start)
    history.append({"stage": "minmax-start", "peak": peak})
    if not math.isfinite(peak):
        return None
    # The start plan is conflict-free and certified: the fallback if no LP step helps.
    cur = SyncOutcome(start, profiles, starts, peak, peak)
    state: OrderState | None = None
    stalls = 0
    for step in range(MAX_LPS):
        if step and time.perf_counter() > deadline:
            history.append({"stage": "time-limit"})
            break
        t1 = time.perf_counter()
        st, _, plan, z, state, changed, iters = minmax_plan(
            problem, layout, phis, specs, cur.plan, state, min_margin)
        if plan is None:
            history.append({"stage": "minmax", "status": st.value})
            break
        prof, s0, pk = certify(problem, layout, plan)
        history.append({"stage": "minmax", "lp_peak": z, "peak": pk, "orders_changed": changed,
                        "lp_iterations": iters, "seconds": time.perf_counter() - t1})
        if abs(pk - z) > verify_tol(problem, plan.period):
            history[-1]["rejected"] = "certified peak differs from the LP"
            break
        if pk > cur.peak + verify_tol(problem, plan.period):
            history[-1]["rejected"] = "certified peak rose"
            break
        # Equal peaks are kept too: the new plan's ties let the next reading flip orders.
        progress = pk < cur.peak * (1 - PROGRESS)
        cur = SyncOutcome(plan, prof, s0, pk, z)
        stalls = 0 if progress else stalls + 1
        if stalls >= 2 or (not progress and changed == 0):
            break
    return cur


def _solution(
    problem: ControlProblem, objective: str, layout: Layout, out: SyncOutcome,
    specs: Sequence[ZoneSpec], min_margin: float, constant: ConstantSpeedComparison | None,
    history: list[dict[str, Any]], seconds: float, stops: dict[str, float],
    ramps: str = "",
) -> Solution:
    slack = point_slack(problem, list(out.profiles))
    mask = counted_points(problem)
    margin = float(np.min(slack[mask])) if mask.any() else float("inf")
    tol = verify_tol(problem, out.plan.period)
    binding = np.flatnonzero(mask & (slack <= margin + tol))
    robots = []
    for r, b, a, prof, s0, mr in zip(problem.robots, layout.bases, out.plan.alphas, out.profiles,
                                     out.starts, layout.laps, strict=True):
        info = {"kind": r.basis, "count": b.size, "degree": b.degree,
                "merge_tolerance": r.merge_tolerance}
        coef, knots = (None, None) if b.is_cells else (a, b.knots)
        # With limits (one constant speed per robot, _schedule.constant_speeds) the drivable
        # motion is the cell profile itself; the limits go with it so tools drive it so.
        acc, dec = (cell_limits(r, prof.breakpoints) if not isinstance(prof, DrivableProfile)
                    and (r.max_accel is not None or r.max_decel is not None) else (None, None))
        robots.append(RobotSolution(r.name, r.length, prof, prof.period, info, coef, knots,
                                    acc, dec, start=float(s0), laps_per_period=int(mr)))
    minmax = [h for h in history if h.get("stage") == "minmax" and "peak" in h]
    stats = {
        "schedule": "synchronised",
        "laps_per_period": list(layout.laps),
        "zones": len(specs),
        "iterations": len(minmax),
        "peaks": [h["peak"] for h in minmax],
        "orders_changed": [h["orders_changed"] for h in minmax],
        "history": history,
        "seconds": seconds,
        "basis_sizes": [b.size for b in layout.bases],
        "supervised_stop_seconds": stops,
        "time_limited": any(h.get("stage") == "time-limit" for h in history),
    }
    status, message = Status.OPTIMAL, "verified (synchronised: certified by exact simulation)"
    if ramps == "drivable":
        stats["acceleration_limits"] = (
            "cells driven with their ramps on one common period, re-certified (theory §12)")
        message = ("verified (synchronised, drivable with the acceleration limits: certified "
                   "by exact simulation of the motions with their ramps)")
    if ramps == "constant":
        stats["acceleration_limits"] = "one constant speed per robot (no acceleration needed)"
        message = ("verified (synchronised, one constant speed per robot under the acceleration "
                   "limits: certified by exact simulation)")
        for rs in robots:
            # A constant-speed loop has no ramp: the drivable motion is the cell profile.
            if rs.motion.peak_accel > 0 or rs.motion.peak_decel > 0:
                status, message = Status.ERROR, (
                    f"verification failed: {rs.name}'s synchronised motion needs acceleration "
                    "ramps, so its event times are not the planned ones")
    if any(v > 0 for v in stops.values()):
        status, message = Status.ERROR, (
            "verification failed: the stop-and-go supervisor stops robots on the synchronised "
            f"plan ({', '.join(f'{n} {v:.3g} s' for n, v in stops.items() if v > 0)} over two "
            "periods), so its zone rows do not hold")
    if objective == "margin" and margin <= tol:
        status, message = Status.INFEASIBLE, (
            f"no conflict-free synchronised plan stabilises every point: best margin "
            f"{margin:.6g} <= 0 field units/s")
    return Solution(
        objective, status, margin, out.peak, tuple(robots), slack,
        binding if status is Status.OPTIMAL else np.zeros(0, dtype=np.intp), constant, message,
        tuple(int(i) for i in np.flatnonzero(mask & (slack <= tol))) if status is
        Status.INFEASIBLE else (),
        out.lp_value, min_margin, stats, schedule="synchronised", period=out.plan.period,
    )
