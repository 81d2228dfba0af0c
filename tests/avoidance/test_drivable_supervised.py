"""Stop-and-go with acceleration limits: the supervisor drives the drivable motion itself.

Two rounded-rectangle loops crossing in a warehouse (a new-user scenario), 0.5 m/s² limits.
The supervised trajectories must obey the output contract and the limits, keep the clearance,
and lose per lap no more than the waiting the plan was made for. The motion is physical
everywhere: between stops the drivable one, at a stop braking at -0.5 m/s² to rest at the stop
point and re-accelerating at 0.5 m/s² (continuous speed, no jump anywhere).
"""

from __future__ import annotations

import numpy as np

from persimon.avoidance import plan_with_avoidance, supervise
from persimon.scenario import scenario_from_dict


def _doc() -> dict:
    robot = {"footprint": {"radius": 2.6}, "consumption": 1.0,
             "speed": {"min": 0.1, "max": 0.8, "max_accel": 0.5, "max_decel": 0.5},
             "basis": {"kind": "rectangular", "count": 24}}
    box = {"width": 5, "height": 5, "corner_radius": 1.0}
    return {
        "points": {"grid": {"spacing": 1.0, "rectangle": [0, 0, 10, 6]},
                   "production": {"base": 0.01, "bumps": [
                       {"center": [2, 4.5], "sigma": 0.8, "amplitude": 0.08}]}},
        "robots": [
            {"name": "west", "path": {"rounded_rectangle": {"center": [3, 3], **box}}, **robot},
            {"name": "east", "path": {"rounded_rectangle": {"center": [7, 3], **box}},
             **robot, "start": 15.0},
        ],
    }


def test_supervised_drivable_motion_obeys_limits_and_bounds() -> None:
    sc = scenario_from_dict(_doc())
    sol, _ = plan_with_avoidance(sc, policy="fcfs")
    assert all(r.limited for r in sol.robots)
    bound = sol.stats["waiting_per_lap"]
    T = max(r.period for r in sol.robots)
    run = supervise(sc, {r.name: r.motion for r in sol.robots}, 12 * T, policy="fcfs")
    clearance = 2 * 0.2 + sc.avoidance.safety_distance  # default body radius 0.2 m
    for r, robot in zip(sol.robots, sc.robots, strict=True):
        tr = run.trajectories[r.name]
        dt = np.diff(tr.t)
        # the knot contract, continuity (limited) and the limits, from the trajectory itself
        np.testing.assert_allclose(tr.s[:-1] + tr.v[:-1] * dt + tr.a[:-1] * dt**2 / 2, tr.s[1:],
                                   atol=1e-7)
        np.testing.assert_allclose(tr.v[:-1] + tr.a[:-1] * dt, tr.v[1:], rtol=0, atol=1e-9)
        assert np.max(tr.a) <= 0.5 * (1 + 1e-9)
        assert np.min(tr.a) >= -0.5 * (1 + 1e-9)
        assert np.max(tr.v) <= 0.8 * (1 + 1e-9)
        per_lap = run.stop_time_per_lap(r.name, float(robot.start), robot.path.length)
        assert np.max(per_lap) <= bound[r.name] + 1e-6
    assert sum(len(v) for v in run.stops.values()) > 0  # the crossing is really exercised
    for pair in run.min_distance.values():
        for d in (pair.values() if isinstance(pair, dict) else [pair]):
            assert d >= clearance - 1e-9
