"""The ``synchronised`` schedule: one common period, optimised phases (theory §12).

``solve_synchronised`` turns the zones into occupancy stretches (:func:`zone_specs`), runs
the search (:mod:`persimon.controllers._sync_search`: start plans, the orders → LP → certify
iteration, which never accepts a step that raises the certified peak, zone-order moves), makes
the plan drivable under acceleration limits (:mod:`persimon.controllers._sync_drivable`),
checks it under the stop-and-go supervisor and writes the :class:`Solution`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import as_scipy
from persimon.controllers._accel import cell_limits
from persimon.controllers._basis import build_basis
from persimon.controllers._highs import Status
from persimon.controllers._laps import lap_candidates
from persimon.controllers._problem import ControlProblem, accel_limited
from persimon.controllers._solution import ConstantSpeedComparison, RobotSolution, Solution
from persimon.controllers._sync_drivable import make_drivable
from persimon.controllers._sync_lp import Layout, ZoneSpec
from persimon.controllers._sync_programs import (
    certify,
    verify_tol,
)
from persimon.controllers._sync_search import (
    LAP_CANDIDATES,
    LAP_SCREEN,
    SyncOutcome,
    margin_search,
    minmax_search,
)
from persimon.controllers._verify import counted_points, point_slack
from persimon.errors import InfeasibleError, InputError
from persimon.motion import DrivableProfile

__all__ = ["NotDrivableError", "SyncOutcome", "certify", "solve_synchronised", "zone_specs"]

FloatArray = NDArray[np.float64]

#: Plans made drivable under acceleration limits, each with a wider zone gap than the last.
DRIVABLE_ATTEMPTS = 3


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
    phis = [as_scipy(b.phi(r.arcs)) for b, r in zip(bases, problem.robots, strict=True)]
    history: list[dict[str, Any]] = []
    limited = accel_limited(problem)
    extra = 0.0
    floor = min_margin
    for attempt in range(DRIVABLE_ATTEMPTS if limited else 1):
        specs = zone_specs(problem, zones, _widened(gap, extra), brake)
        try:
            if objective == "minmax":
                best = minmax_search(problem, bases, phis, specs, candidates, floor, seeds,
                                      history, deadline)
            else:
                best = margin_search(problem, bases, phis, specs, candidates[:LAP_CANDIDATES],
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
        # Re-plan on the lap vector found (the screening would pick it again).
        candidates = [best[1].laps]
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
