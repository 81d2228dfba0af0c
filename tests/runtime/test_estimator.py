"""Each agent estimates the production from its own observations and re-plans its own
controller (theory §10, distributed): against the simulator's observing integrator, and two
real agent processes over loopback."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from persimon.controllers import solve, write_solution
from persimon.motion import Trajectory
from persimon.runtime import AgentConfig, free_base_port, runtime_zones
from persimon.runtime._agent import Agent
from persimon.runtime._estimator import AgentEstimator
from persimon.runtime._setup import robot_motion
from persimon.scenario import scenario_from_dict
from persimon.sim import observe_linear

# Two circles of radius 2 m, centres 5 m apart (no zone: 1 m between the paths), footprints of
# 1 m. The point (0, 0) is 0.5 m from both paths: shared; every other point is 0.5 m or less
# from one path and more than 1 m from the other: its robot's own.
TWO = {
    "points": {"xy": [[-4.5, 0.0], [-2.5, 2.0], [0.0, 0.0], [2.5, -2.0], [4.5, 0.0],
                      [-2.5, -2.0]],
               "production": [0.05, 0.02, 0.04, 0.03, 0.06, 0.01]},
    "robots": [{"name": n, "path": {"circle": {"center": [c, 0.0], "radius": 2.0}},
                "footprint": {"radius": 1.0}, "consumption": 1.0,
                "speed": {"min": 0.2, "max": 1.0}, "basis": {"kind": "rectangular", "count": 12}}
               for n, c in (("west", -2.5), ("east", 2.5))],
}
OWN = {"west": [0, 1, 5], "east": [3, 4]}


def test_agent_observations_are_the_observing_integrators() -> None:
    # The agent detects its footprint's arrivals and departures from its reference s(t) step
    # by step; the simulator's observing integrator finds them from the same planned
    # trajectory by its own event code. Noise-free, the first re-plan's batch must be the
    # integrator's observations at the agent's own points up to that time.
    sc = scenario_from_dict(TWO)
    sol = solve(sc)
    motion = robot_motion(sc, sol, 0)
    a = Agent("west", sc.robots[0].path, motion, runtime_zones(sc), AgentConfig(dt=0.01),
              start=0.0)
    est = AgentEstimator(sc, sol, "west", 0.8 * sc.points.production, replan_every=2.0)
    a.estimator = est
    np.testing.assert_array_equal(np.flatnonzero(est.own), OWN["west"])
    while not est.replans:
        a.step(0.0)
    t_r = est.replans[0]["t"]
    batch = est.last_batch
    tr = Trajectory.from_profile(motion, 0.0, t_r)
    arcs = [sc.coverage()[0]]
    c = np.asarray([sc.robots[0].consumption])
    _, _, obs, _ = observe_linear(arcs, c, sc.points.production, [tr], 0.0, t_r,
                                  np.zeros(sc.n_points))
    keep = np.isin(obs.point, OWN["west"])
    order = np.lexsort((obs.time[keep], obs.point[keep]))
    mine = np.lexsort((batch.time, batch.point))
    np.testing.assert_array_equal(batch.point[mine], obs.point[keep][order])
    # Crossing times are interpolated within a step: exact where s(t) is linear there (the
    # arc ends of this plan lie in constant-speed stretches; measured 1e-14).
    assert batch.gap.size == 3
    np.testing.assert_allclose(batch.gap[mine], obs.gap[keep][order], atol=1e-6)
    np.testing.assert_allclose(batch.z / batch.gap, sc.points.production[batch.point],
                               rtol=1e-12)
    # The re-plan is the own-rows margin LP for the learnt rates (prior at the shared point,
    # minus east's contribution there in the initial plan).
    est_p = np.asarray(est.estimates[-1])
    np.testing.assert_allclose(est_p[OWN["west"]], sc.points.production[OWN["west"]],
                               rtol=1e-12)
    assert est_p[2] == 0.8 * sc.points.production[2]
    assert est.replans[0]["status"] == "optimal"
    assert est.replans[0]["margin_estimated"] > 0
    # Switched in within one lap, following the plan outside any zone, where the new plan's
    # speed is the current one (to one step of braking): the agent drives the new controller.
    s_r = a.ref.s
    while "applied_at" not in est.replans[0] and a.ref.s < s_r + a.L:
        a.step(0.0)
    assert est.replans[0]["speed_step"] <= a.config.deceleration * a.config.dt
    assert a.profile is not motion


@pytest.mark.network
@pytest.mark.timeout(150)
def test_two_agent_processes_learn_their_own_points(tmp_path: Path) -> None:
    scen, sol_path = tmp_path / "two.yaml", tmp_path / "sol.json"
    scen.write_text(yaml.safe_dump(TWO))
    sc = scenario_from_dict(TWO)
    write_solution(solve(sc), sol_path)
    port = free_base_port(3)
    # The epoch leaves time for both interpreters to start on a loaded machine.
    epoch = time.time() + 20.0
    procs = {
        name: subprocess.Popen(
            [sys.executable, "-m", "persimon", "agent", str(scen), "--solution", str(sol_path),
             "--robot", name, "--duration", "130", "--speedup", "20", "--epoch", str(epoch),
             "--base-port", str(port), "--adaptive", "--prior", "scale:0.8",
             "--replan-every", "1"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for name in ("west", "east")
    }
    out = {}
    for name, p in procs.items():
        stdout, stderr = p.communicate(timeout=120)
        assert p.returncode == 0, stderr
        out[name] = json.loads(stdout.strip().splitlines()[-1])
    p_true = sc.points.production
    for name, summary in out.items():
        ad = summary["adaptive"]
        assert ad["own_points"] == len(OWN[name])
        est = np.asarray(ad["estimates"][-1])
        # Noise-free: exact at its own points once observed (from lap 2), the prior elsewhere.
        np.testing.assert_allclose(est[OWN[name]], p_true[OWN[name]], rtol=1e-9)
        others = np.setdiff1d(np.arange(p_true.size), OWN[name])
        np.testing.assert_array_equal(est[others], 0.8 * p_true[others])
        assert len(ad["replans"]) >= 2
        assert all(r["status"] == "optimal" and r["margin_estimated"] > 0 for r in ad["replans"])
        assert summary["laps"] > 2.5
        # Switched in without a speed step: tracking stays within the zones' margin.
        assert all(r["speed_step"] <= 1e-2 for r in ad["replans"] if "speed_step" in r)
        assert summary["max_tracking_error"] < summary["tracking_margin"]
