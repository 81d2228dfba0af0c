"""What a simulated run really did, recomputed from its trajectories: laps, stops, distances.

A simulation file keeps each robot's exact trajectory ``s(t)``; a stop of the collision
supervisor is a knot interval with no progress. Everything here is derived from those knots
(never from a summary the writer chose to store), so the report shows the motion the robots
actually drove.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "RunFacts",
    "constant_speed_comparison",
    "run_facts",
    "waiting_per_lap",
    "waiting_warning",
]


@dataclass(frozen=True)
class RunFacts:
    """Per robot facts of one simulated run.

    Attributes
    ----------
    laps : dict of str to float
        Laps driven, ``(s_end - s_start) / L``.
    stops : dict of str to int
        Number of stops (maximal runs of knot intervals without progress).
    waiting_share : dict of str to float
        Time spent stopped over the run's duration, in [0, 1].
    min_distance : dict of (str, str) to float
        Exact minimum centre distance (m) of every pair of robots over the run.
    """

    laps: dict[str, float]
    stops: dict[str, int]
    waiting_share: dict[str, float]
    min_distance: dict[tuple[str, str], float]


def run_facts(scenario: Any, simulation: Any) -> RunFacts:
    """Laps, stops, waiting share and minimum distances of ``simulation`` (see :class:`RunFacts`).

    Examples
    --------
    One robot on a 4 m loop driving 1 m/s for 2 s, waiting 2 s, then 2 s again: 1 lap, one
    stop, a third of the time waiting.

    >>> from types import SimpleNamespace as NS
    >>> tr = NS(t=np.array([0.0, 2, 4, 6]), s=np.array([0.0, 2, 2, 4]), length=4.0)
    >>> sc = NS(robots=[NS(name="a", path=None)])
    >>> f = run_facts(sc, NS(robot_names=("a",), trajectories=(tr,)))
    >>> f.laps["a"], f.stops["a"], round(f.waiting_share["a"], 6)
    (1.0, 1, 0.333333)
    """
    laps: dict[str, float] = {}
    stops: dict[str, int] = {}
    share: dict[str, float] = {}
    for name, tr in zip(simulation.robot_names, simulation.trajectories, strict=True):
        t = np.asarray(tr.t, dtype=np.float64)
        s = np.asarray(tr.s, dtype=np.float64)
        still = np.diff(s) == 0
        laps[name] = (float(s[-1]) - float(s[0])) / float(tr.length)
        # A stop starts where a still interval follows a moving one (or opens the run).
        stops[name] = int(np.count_nonzero(still & ~np.concatenate(([False], still[:-1]))))
        share[name] = float(np.sum(np.diff(t)[still])) / max(float(t[-1] - t[0]), 1e-300)
    dist: dict[tuple[str, str], float] = {}
    robots = list(scenario.robots)
    if len(robots) > 1:
        from persimon.avoidance import min_distance_exact

        trajs = dict(zip(simulation.robot_names, simulation.trajectories, strict=True))
        for i, a in enumerate(robots):
            for b in robots[i + 1 :]:
                d, _ = min_distance_exact(a.path, trajs[a.name], b.path, trajs[b.name])
                dist[(a.name, b.name)] = d
    return RunFacts(laps, stops, share, dist)


def constant_speed_comparison(scenario: Any, *, with_waiting: bool = False) -> Any:
    """The margin and periods with every robot at ``v_max`` everywhere, from the scenario.

    For solution files that do not carry the comparison (``load_solution`` reads only the
    speeds): recomputed with :func:`persimon.controllers.stability_margin`, so the report
    shows the number a solve would have written. ``with_waiting`` (a plan made with
    ``--avoid-collisions``): the *guaranteed* margin of constant max speed, with its own
    worst-case stop-and-go waiting (:func:`persimon.avoidance.guaranteed_margin`, FCFS), as
    ``solve --avoid-collisions`` writes it.
    """
    from persimon.avoidance import constant_speed_guarantee, fastest_profiles
    from persimon.controllers import ConstantSpeedComparison, stability_margin

    if with_waiting:
        return constant_speed_guarantee(scenario)
    profiles = list(fastest_profiles(scenario).values())
    margin = float(stability_margin(scenario, profiles))
    return ConstantSpeedComparison(margin, None, np.array([p.period for p in profiles]))


def planned_waiting(solution: Any) -> dict[str, float]:
    """``Δ_r`` (s) the solution was planned with (``solve --avoid-collisions``), else ``{}``."""
    stats = getattr(solution, "stats", None) or {}
    waiting = stats.get("waiting_per_lap") or {}
    return {str(k): float(v) for k, v in waiting.items() if float(v) > 0}


def waiting_per_lap(facts: RunFacts, simulation: Any) -> dict[str, float]:
    """Mean stop time per lap driven (s) of every robot in the run."""
    out = {}
    for name, tr in zip(simulation.robot_names, simulation.trajectories, strict=True):
        span = float(tr.t[-1] - tr.t[0])
        laps = facts.laps[name]
        out[name] = facts.waiting_share[name] * span / laps if laps > 0 else float("inf")
    return out


def waiting_warning(scenario: Any, profiles: Any, simulation: Any) -> str | None:
    """A warning when the run's own waiting makes the plan worse than constant maximum speed.

    With the mean stop time per lap this run measured, ``Δ_r``, the plan's margin becomes
    ``min_q Σ_r c_r τ_r/(T_r + Δ_r) − p`` (theory §5; a lower bound, since coverage while
    waiting is not counted). If that is below the margin of every robot at ``v_max`` (without
    waiting), the plan is worse than not planning at all under this supervisor. ``None`` if
    the run did not wait, or the plan stays ahead.
    """
    from persimon.controllers import stability_margin

    facts = run_facts(scenario, simulation)
    if not any(v > 0 for v in facts.waiting_share.values()):
        return None
    wait = waiting_per_lap(facts, simulation)
    if not all(np.isfinite(list(wait.values()))):
        return None
    with_wait = float(stability_margin(scenario, profiles, wait))
    constant = float(constant_speed_comparison(scenario).stability_margin)
    if with_wait >= constant:
        return None
    waits = ", ".join(f"{n} {w:.3g} s" for n, w in wait.items())
    return (
        f"with the waiting of this run (mean per lap: {waits}) the plan's stability margin "
        f"drops to {with_wait:.4g} field units/s, below {constant:.4g} at constant maximum "
        "speed; plan with the waiting (solve --avoid-collisions) or drive at maximum speed"
    )
