"""Side-by-side figures of a synchronised plan and the independent alternatives (issue 13).

Every figure is measured the same way, independently of any LP: the stop-and-go supervisor
runs the robots for ``duration`` seconds from the start positions the plan was made for, and
the exact event simulator integrates the field along the supervised trajectories (stops
included) from ``Z = 0``. The peak reported is the largest field over the run.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from persimon.motion import SpeedProfile

__all__ = ["Supervised", "compare_schedules", "supervised_run"]


@dataclass(frozen=True)
class Supervised:
    """One supervised, exactly simulated run."""

    label: str
    peak: float
    stop_seconds: float
    stops: int
    min_distance: float
    clearance: float
    seconds_to_plan: float
    stats: dict[str, Any] = field(default_factory=dict)


def supervised_run(scenario: Any, profiles: dict[str, SpeedProfile], duration: float,
                   label: str, plan_seconds: float = 0.0) -> Supervised:
    """Supervise and simulate ``profiles`` from the scenario's starts for ``duration`` s."""
    from persimon.avoidance import clearances, supervise
    from persimon.sim import simulate

    run = supervise(scenario, profiles, duration)
    res = simulate(scenario, run.trajectories, duration, samples=200)
    names = [r.name for r in scenario.robots]
    dmin = min((run.min_distance[a][b] for a in names for b in names if a != b
                and b in run.min_distance.get(a, {})), default=float("inf"))
    clear = min(clearances(scenario).values(), default=0.0)
    n_stops = sum(len(v) for v in run.stops.values())
    return Supervised(label, float(res.peak_field), float(sum(run.stop_time(n) for n in names)),
                      n_stops, float(dmin), float(clear), plan_seconds)


def compare_schedules(scenario: Any, *, periods: float = 20.0) -> dict[str, Supervised]:
    """Synchronised minmax vs independent margin, ``--avoid-collisions`` and constant v_max."""
    import time

    from persimon.avoidance import fastest_profiles, plan_with_avoidance
    from persimon.controllers._solution import with_solution_starts
    from persimon.controllers._solve import solve

    t = time.perf_counter()
    sync = solve(scenario, "minmax")
    t_sync = time.perf_counter() - t
    t = time.perf_counter()
    margin = solve(scenario, "margin")
    t_margin = time.perf_counter() - t
    t = time.perf_counter()
    avoid, _ = plan_with_avoidance(scenario)
    t_avoid = time.perf_counter() - t
    const = fastest_profiles(scenario)
    longest = max([sync.period or 0.0] + [r.period for s in (margin, avoid) for r in s.robots])
    D = periods * float(longest)
    by = {r.name: r.profile for r in sync.robots}
    from persimon.avoidance import find_zones
    from persimon.avoidance._supervisor import Supervisor
    from persimon.errors import ScenarioError

    try:  # the scenario's own starts, unless two of them lie inside one zone
        Supervisor(find_zones(scenario)).run([r.name for r in scenario.robots],
                                             [const[r.name] for r in scenario.robots],
                                             [r.start for r in scenario.robots], 1e-3)
    except ScenarioError:
        scenario = with_solution_starts(scenario, sync)
    out = {
        "synchronised": replace(supervised_run(with_solution_starts(scenario, sync), by, D,
                                               "synchronised (minmax)", t_sync),
                                stats=dict(sync.stats)),
        "margin": supervised_run(scenario, {r.name: r.profile for r in margin.robots}, D,
                                 "independent margin", t_margin),
        "avoid": supervised_run(scenario, {r.name: r.profile for r in avoid.robots}, D,
                                "independent --avoid-collisions", t_avoid),
        "constant": supervised_run(scenario, const, D, "constant max speed"),
    }
    out["synchronised_predicted"] = Supervised(
        "synchronised predicted", float(sync.predicted_max_field or np.nan), 0.0, 0,
        float("nan"), float("nan"), t_sync)
    return out
