"""Schedules: how the robots' periods relate, looked up by name (theory §12).

``independent``: every robot its own period, no timing shared (the §4 LPs in ``_solve.py``).
``synchronised``: one common period and planned phases, conflict-free zones
(:mod:`persimon.controllers._synchronised`). The default is ``synchronised`` for the minmax
objective with two or more robots, else ``independent``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from persimon.controllers._highs import Status
from persimon.controllers._problem import ControlProblem
from persimon.controllers._solution import ConstantSpeedComparison, RobotSolution, Solution
from persimon.controllers._verify import counted_points, point_slack
from persimon.errors import InfeasibleError, InputError
from persimon.motion import SpeedProfile

__all__ = [
    "SCHEDULES",
    "brake_distances",
    "constant_speeds",
    "gaps_of",
    "resolve_schedule",
    "solve_scheduled",
]

SCHEDULES = ("independent", "synchronised")


def resolve_schedule(objective: str, n_robots: int, schedule: str | None) -> str:
    """The schedule to use: the one asked for, else the default for the objective."""
    if schedule is None:
        return "synchronised" if objective == "minmax" and n_robots >= 2 else "independent"
    if schedule not in SCHEDULES:
        msg = f"--schedule must be one of {', '.join(SCHEDULES)} (got {schedule!r})"
        raise InputError(msg)
    if n_robots == 1:
        # One robot: the common period is its own; the §4 LP is exact and is used as is.
        return "independent"
    return schedule


def gaps_of(scenario: Any) -> dict[tuple[str, str], float]:
    """Zone time gap per robot pair (s): ``avoidance.min_gap``, else 0.

    Nothing else needs time between two occupancies: the occupancy starts at the braking
    point where stop-and-go commits (:func:`brake_distances`), the stop point already lies
    ``v_max · reaction_latency`` further out, and the LP keeps a rounding guard
    (``_sync_lp.ZONE_GUARD``). ``min_gap`` buys slack for timing disturbances (a late
    runtime agent) at the price of a longer common period (theory §12).
    """
    av = scenario.avoidance
    given = getattr(av, "min_gap", None)
    g = 0.0 if given is None else float(given)
    names = [r.name for r in scenario.robots]
    return {(a, b): g for i, a in enumerate(names) for b in names[i + 1 :]}


def brake_distances(scenario: Any) -> dict[str, float]:
    """Longest braking distance ``v_max²/(2 d)`` (m) per robot, ``d`` its braking limit.

    The supervisor and the runtime ask for a zone at the braking point ``v²/(2 d)`` before
    the stop point (``v`` the plan's speed there, at most ``v_max``): a synchronised plan's
    occupancy starts this far before the stop point, so no robot ever asks while another
    holds the zone, at any planned speed (theory §12).
    """
    from persimon.avoidance import braking_of

    brk = braking_of(scenario)
    return {
        r.name: float(np.max(r.speed.v_max)) ** 2 / (2.0 * brk[r.name].deceleration)
        for r in scenario.robots
    }


def constant_speeds(problem: ControlProblem) -> ControlProblem:
    """``problem`` with one slowness cell per robot: one constant speed along the whole loop.

    The fallback under acceleration limits when the cell plan cannot be made drivable: a
    periodic motion at constant speed needs no acceleration at all, so the cell profile *is*
    the drivable motion under any limits and every event time stays linear (theory §12).
    """
    import dataclasses

    robots = tuple(dataclasses.replace(r, basis="rectangular", count=1) for r in problem.robots)
    return dataclasses.replace(problem, robots=robots)


def _constant_speeds_can_stabilise(problem: ControlProblem, min_margin: float) -> None:
    """Refuse early when no constant speeds keep the field bounded.

    At one constant speed a robot covers point ``q`` for the fraction ``ℓ_r(q)/L_r`` of every
    lap whatever the speed, so the margin ``min_q Σ_r c_r ℓ_r(q)/L_r − p(q)`` (theory §2) is
    the same for every synchronised constant-speed plan: that of constant maximum speed.
    """
    profiles = [SpeedProfile(r.limit_breakpoints, r.v_max) for r in problem.robots]
    slack = point_slack(problem, profiles)
    mask = counted_points(problem)
    bad = np.flatnonzero(mask & (slack <= min_margin))
    if bad.size:
        shown = ", ".join(str(int(i)) for i in bad[:5]) + (" ..." if bad.size > 5 else "")
        msg = (
            "with acceleration limits the synchronised cell plan could not be driven "
            "conflict-free, and at one constant speed per robot (theory §12) points "
            f"{shown} ({bad.size} in all) are not kept bounded with margin > {min_margin:g} "
            f"(best margin {float(np.min(slack[mask])):.4g} field units/s at any constant "
            "speeds); use --objective margin (independent, drivable with the limits) or drop "
            "speed.max_accel / max_decel"
        )
        raise InfeasibleError(msg, tuple(int(i) for i in bad))


def _synchronised(source: Any, problem: ControlProblem, objective: str, **kw: Any) -> Solution:
    from persimon.controllers._synchronised import NotDrivableError, solve_synchronised

    zones = kw.pop("zones", None)
    min_gap = kw.pop("min_gap", None)
    laps = kw.pop("laps", None)
    gap: float | Mapping[tuple[str, str], float] = 0.0 if min_gap is None else float(min_gap)
    if source is not None:
        if zones is None:
            from persimon.avoidance import find_zones

            zones = find_zones(source)
        if min_gap is None:
            gap = gaps_of(source)
        if laps is None:
            laps = [getattr(r, "laps_per_period", None) for r in source.robots]
        from persimon.avoidance import braking_of

        kw.setdefault("brake", brake_distances(source))
        kw.setdefault("braking", braking_of(source))
    try:
        return solve_synchronised(problem, objective, zones=zones or (), gap=gap, laps=laps,
                                  **kw)
    except NotDrivableError:
        # Acceleration limits and the cell plan could not be driven conflict-free: one
        # constant speed per robot needs no acceleration at all (theory §12).
        fixed = constant_speeds(problem)
        _constant_speeds_can_stabilise(fixed, float(kw.get("min_margin", 0.0)))
        return solve_synchronised(fixed, objective, zones=zones or (), gap=gap, laps=laps,
                                  **kw)


_TABLE: dict[str, Callable[..., Solution]] = {"synchronised": _synchronised}


def solve_scheduled(
    source: Any,
    problem: ControlProblem,
    objective: str,
    schedule: str,
    *,
    constant: ConstantSpeedComparison,
    **options: Any,
) -> Solution:
    """Solve with a non-independent schedule; an infeasible plan comes back as a status."""
    try:
        return _TABLE[schedule](source, problem, objective, constant=constant, **options)
    except InfeasibleError as e:
        profiles = [SpeedProfile(r.limit_breakpoints, r.v_max) for r in problem.robots]
        slack = point_slack(problem, profiles)
        mask = counted_points(problem)
        robots = tuple(
            RobotSolution(r.name, r.length, p, p.period) for r, p in zip(problem.robots,
                                                                        profiles, strict=True)
        )
        return Solution(
            objective, Status.INFEASIBLE, float(np.min(slack[mask])) if mask.any() else 0.0,
            None, robots, slack, np.zeros(0, dtype=np.intp), constant, str(e), e.points,
            schedule=schedule,
        )
