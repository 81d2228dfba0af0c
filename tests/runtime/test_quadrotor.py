"""Quadrotors: the point-mass tracker at the model's limits, hover, altitude-separated zones."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from persimon.avoidance import find_zones
from persimon.geometry import ClosedPath
from persimon.motion import DrivableProfile, SpeedProfile
from persimon.runtime import (
    DEFAULT_TRACKING_MARGIN,
    PathSampler,
    PointMassTracker,
    ReferenceMotion,
)
from persimon.scenario import QuadrotorModel, scenario_from_dict
from persimon.scenario._robot_models import GRAVITY


def test_acceleration_bound_hand_derived() -> None:
    # tilt 20°: g tan 20° = 9.80665 · 0.36397 = 3.5693 m/s²; thrust ratio 1.05 allows only
    # arccos(1/1.05) = 17.75°, so the thrust limit binds: g tan 17.75° = 3.1393 m/s².
    assert QuadrotorModel(1.0, 20.0, 2.0).acceleration_bound == pytest.approx(
        GRAVITY * math.tan(math.radians(20.0)))
    assert QuadrotorModel(1.0, 20.0, 1.05).acceleration_bound == pytest.approx(
        GRAVITY * math.sqrt(1.05**2 - 1.0), rel=1e-12)


def run_quad(path: ClosedPath, v: float, a: float, steps: int,
             stop: tuple[int, int] | None = None) -> tuple[float, PointMassTracker, list]:
    # The drivable motion at the model's own bound, tracked with that bound as saturation.
    prof = DrivableProfile(SpeedProfile(np.array([0.0, path.length / 2, path.length]),
                                        np.array([v, 0.5 * v])), max_accel=a, max_decel=a)
    ps, ref = PathSampler(path), ReferenceMotion(prof, 0.0, a, a)
    r = ps.reference(ref.s, ref.sdot, ref.sddot)
    tr = PointMassTracker(r.px, r.py, r.vx, r.vy, a)
    worst, at_rest = 0.0, []
    for k in range(steps):
        if stop and k == stop[0]:
            ref.brake_to(ref.s + ref.braking_distance())
        if stop and k == stop[1]:
            ref.release()
        ref.advance(0.01)
        r = ps.reference(ref.s, ref.sdot, ref.sddot)
        tr.step(r, 0.01)
        worst = max(worst, tr.error(r))
        if ref.mode == "halt":
            at_rest.append((tr.error(r), tr.xi))
    return worst, tr, at_rest


def test_curved_path_at_the_models_limits_stays_within_the_margin() -> None:
    # Circle R = 1 m, tilt 15°: a_max = g tan 15° = 2.628 m/s². Cruise at 1.5 m/s needs
    # v²/R = 2.25 m/s² centripetal (86 % of the bound); the ramps use the full bound.
    model = QuadrotorModel(2.0, 15.0, 2.0)
    a = model.acceleration_bound
    path = ClosedPath.circle([0.0, 0.0], 1.0, tolerance=0.0005)
    worst, tr, _ = run_quad(path, 1.5, a, 2000)
    assert worst < DEFAULT_TRACKING_MARGIN
    assert tr.saturated > 0   # the tilt bound is reached (ramps on the curve)


def test_hovers_at_a_stop() -> None:
    model = QuadrotorModel(2.0, 20.0, 2.0)
    path = ClosedPath.circle([0.0, 0.0], 1.5, tolerance=0.0005)
    worst, _, at_rest = run_quad(path, 1.0, model.acceleration_bound, 1500, stop=(300, 900))
    assert worst < DEFAULT_TRACKING_MARGIN
    # At rest for ~5 s: the quadrotor hovers on its reference (critically damped, within
    # 1 mm after 2 s: (1 + 3t) e^{-3t} of a few cm) and does not drift.
    tail = at_rest[200:]
    assert len(tail) > 300
    assert max(e for e, _ in tail) < 1e-3
    assert max(v for _, v in tail) < 1e-3


def _two_circles(models: list[dict], body: float = 0.2, speed: dict | None = None) -> Any:
    return scenario_from_dict({
        "points": {"xy": [[0.0, 0.0]], "production": 0.1},
        "robots": [{"name": n, "path": {"circle": {"center": [cx, 0.0], "radius": 1.0}},
                    "footprint": {"radius": 0.5}, "consumption": 1.0,
                    "speed": speed or {"min": 0.2, "max": 1.0}, "body_radius": body,
                    "model": m,
                    "start": 0.0}
                   for n, cx, m in zip("ab", (0.0, 1.2), models, strict=True)]})


@pytest.mark.parametrize(("models", "zones"), [
    # downwash 0.5 m each: altitudes 1.0 and 2.0 -> gap 1.0 >= 0.5 + 0.5: no conflict
    ([{"kind": "quadrotor", "altitude": 1.0}, {"kind": "quadrotor", "altitude": 2.0}], 0),
    # 1.0 and 1.8 -> gap 0.8 < 1.0: their two crossings are zones
    ([{"kind": "quadrotor", "altitude": 1.0}, {"kind": "quadrotor", "altitude": 1.8}], 2),
    # a ground robot (half-height = body radius 0.2 m) under a quadrotor at 0.8 m: 0.8 >= 0.7
    ([{"kind": "unicycle"}, {"kind": "quadrotor", "altitude": 0.8}], 0),
    # ... at 0.6 m: 0.6 < 0.7, a zone
    ([{"kind": "unicycle"}, {"kind": "quadrotor", "altitude": 0.6}], 2),
    ([{"kind": "unicycle"}, {"kind": "unicycle"}], 2),
])
def test_zone_table_with_altitude_separation(models: list[dict], zones: int) -> None:
    assert len(find_zones(_two_circles(models))) == zones


def test_quadrotor_bound_is_the_planners_limit() -> None:
    from persimon.avoidance import braking_of

    sc = _two_circles([{"kind": "unicycle"},
                       {"kind": "quadrotor", "altitude": 1.0, "max_tilt_deg": 10.0}])
    brk = braking_of(sc)
    # no max_accel/max_decel in the scenario: the unicycle gets braking_deceleration (1.0),
    # the quadrotor g tan 10° = 1.729 m/s² both ways
    assert (brk["a"].deceleration, brk["a"].acceleration) == (1.0, 1.0)
    assert brk["b"].deceleration == pytest.approx(GRAVITY * math.tan(math.radians(10.0)))
    assert brk["b"].acceleration == brk["b"].deceleration


def test_the_planner_plans_within_the_quadrotors_bound() -> None:
    # No max_accel/max_decel in the file: the scenario's limits are the model's bound
    # (g tan 15° = 2.6277 m/s²) for the quadrotors b, c and none for the unicycle a; the
    # solution's drivable motions use at most that bound (the sequential LP's ramps), and a
    # limit given in the file wins over the bound.
    from pathlib import Path

    from persimon.controllers import solve
    from persimon.scenario import load_scenario

    sc = load_scenario(Path(__file__).parent / "data" / "mixed.yaml")
    bound = GRAVITY * math.tan(math.radians(15.0))
    assert np.all(np.isinf(sc.robots[0].speed.max_accel))
    for r in sc.robots[1:]:
        assert np.allclose(r.speed.max_accel, bound, rtol=1e-12)
        assert np.allclose(r.speed.max_decel, bound, rtol=1e-12)
    sol = solve(sc)
    for rs in sol.robots[1:]:
        assert rs.motion is not None
        assert rs.motion.limited
        assert 0.0 < rs.motion.peak_accel <= bound * (1 + 1e-9)
        assert 0.0 < rs.motion.peak_decel <= bound * (1 + 1e-9)
    own = _two_circles([{"kind": "unicycle"}, {"kind": "quadrotor", "altitude": 1.0}],
                       speed={"min": 0.2, "max": 1.0, "max_accel": 0.5})
    assert np.allclose(own.robots[1].speed.max_accel, 0.5)
    assert np.allclose(own.robots[1].speed.max_decel, QuadrotorModel(1.0).acceleration_bound)


@pytest.mark.network
@pytest.mark.timeout(120)
def test_mixed_team_through_simulate_and_run(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # data/mixed.yaml: unicycle a below quadrotors b, c (one zone, b-c). Central: supervise +
    # simulate on the drivable motions; distributed: real agent processes, one per robot.
    from pathlib import Path

    from persimon.avoidance import supervise
    from persimon.controllers import load_solution
    from persimon.runtime import robot_motion, run, runtime_zones
    from persimon.scenario import load_scenario
    from persimon.sim import simulate

    data = Path(__file__).parent / "data"
    sc_path, sol_path = data / "mixed.yaml", data / "mixed_solution.json"
    sc = load_scenario(sc_path)
    sol = load_solution(sol_path, sc)
    zones = runtime_zones(sc)
    assert [sorted(z.names) for z in zones] == [["b", "c"]]
    motions = {r.name: robot_motion(sc, sol, i) for i, r in enumerate(sc.robots)}
    central = supervise(sc, motions, 80.0, zones=zones)
    exact = simulate(sc, central.trajectories, 80.0)
    assert central.min_distance["b"]["c"] >= 0.3   # clearance 0.1 + 0.1 + 0.1
    res = run(sc_path, sol_path, 80.0, speedup=10.0, log=tmp_path / "run.jsonl",
              agent_args=["--request-lead", "0.05"])
    assert res.exit_codes == {"a": 0, "b": 0, "c": 0}
    assert res.breaches == [], res.breaches
    for n in "abc":
        row = res.summary["robots"][n]
        assert row["max_tracking_error"] < row["tracking_margin"]
        assert row["laps"] > 5
    sep = res.summary["min_separation"]
    assert sep["b-c"]["distance"] > sep["b-c"]["clearance"] == pytest.approx(0.3)
    # a flies under b and c: no clearance applies between levels (the zone table's rule)
    assert sep["a-b"]["clearance"] == sep["a-c"]["clearance"] == 0.0
    assert res.summary["peak_field"] == pytest.approx(exact.peak_field, rel=0.1)
