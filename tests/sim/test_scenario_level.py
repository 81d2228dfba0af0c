"""simulate() on a Scenario with a Solution, a mapping of profiles, or trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.errors import InputError
from persimon.motion import SpeedProfile, Trajectory
from persimon.sim import simulate, simulate_arrays

scenario_mod = pytest.importorskip("persimon.scenario")

DOC = {
    "points": {"xy": [[2.0, 0.3], [4.0, 2.0], [2.0, 3.7], [0.3, 2.0], [2.0, 2.0]],
               "production": 0.1},
    "robots": [
        {"name": "a", "path": {"waypoints": [[0, 0], [4, 0], [4, 4], [0, 4]]},
         "footprint": {"radius": 0.8}, "consumption": 2.0, "speed": {"min": 0.1, "max": 1.0},
         "start": 3.0},
        {"name": "b", "path": {"waypoints": [[1, 1], [3, 1], [3, 3], [1, 3]]},
         "footprint": {"radius": 1.2}, "consumption": 1.0, "speed": {"min": 0.1, "max": 1.0}},
    ],
}


def test_profiles_by_name_match_the_array_api() -> None:
    sc = scenario_mod.scenario_from_dict(DOC)
    pa = SpeedProfile([0, 6, 16], [1.0, 0.5])
    pb = SpeedProfile.constant(8.0, 0.8)
    r = simulate(sc, {"b": pb, "a": pa}, 300.0)
    assert r.robot_names == ("a", "b")
    arcs = sc.coverage()
    c = np.stack([np.asarray(x.consumption) for x in sc.robots])
    trs = [Trajectory.from_profile(pa, 3.0, 300.0), Trajectory.from_profile(pb, 0.0, 300.0)]
    ref = simulate_arrays(arcs, c, sc.points.production, trs, 300.0)
    np.testing.assert_allclose(r.final_field, ref.final_field, rtol=1e-12)
    assert r.peak_field == pytest.approx(ref.peak_field, rel=1e-12)


def test_trajectories_with_stops_and_errors() -> None:
    sc = scenario_mod.scenario_from_dict(DOC)
    ta = Trajectory.from_profile(SpeedProfile.constant(16.0, 1.0), 3.0, 200.0)
    tb = Trajectory.from_profile(SpeedProfile.constant(8.0, 0.8), 0.0, 200.0)
    moving = simulate(sc, [ta, tb], 150.0)
    tb_stop = tb.with_stops([(8.0, 100.0)])  # b waits 100 s at its start, one lap in
    stopped = simulate(sc, [ta, tb_stop], 150.0)
    arcs = sc.coverage()
    c = np.stack([np.asarray(x.consumption) for x in sc.robots])
    ref = simulate_arrays(arcs, c, sc.points.production, [ta, tb_stop], 150.0)
    np.testing.assert_allclose(stopped.final_field, ref.final_field, rtol=1e-12)
    assert not np.allclose(stopped.peak_per_point, moving.peak_per_point)
    assert stopped.trajectory("b").s[-1] < moving.trajectory("b").s[-1]
    with pytest.raises(InputError, match="no speed profile or trajectory for robot 'b'"):
        simulate(sc, {"a": ta}, 10.0)
    with pytest.raises(InputError, match="path is 16"):
        simulate(sc, {"a": SpeedProfile.constant(10.0, 1.0), "b": tb}, 10.0)
