"""The distributed run agrees with the central supervised simulation (issue 11 §2).

Same scenario (data/cross.yaml: two robots, one zone, two-cell profiles driven with braking
and acceleration ramps), same plan, same zone table. The runtime's figures come from the
agents' own summaries and the monitor's field; the central ones from ``supervise`` +
``simulate`` on the same drivable motions (``robot_motion``), never from the runtime.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from persimon.avoidance import braking_of, supervise, worst_case_waiting
from persimon.controllers import load_solution
from persimon.runtime import robot_motion, run, runtime_zones
from persimon.scenario import load_scenario
from persimon.sim import simulate

DATA = Path(__file__).parent / "data"
CROSS, CROSS_SOL = DATA / "cross.yaml", DATA / "cross_solution.json"


@pytest.mark.network
@pytest.mark.timeout(150)
def test_runtime_agrees_with_the_central_supervisor(tmp_path: Path) -> None:
    # Drivable period 7.78 s + waits: > 20 laps each. x10: 18 wall s; the speed-up changes
    # nothing in scenario time (grants are stamped and honoured at their scenario time).
    duration, speedup = 180.0, 10.0
    sc = load_scenario(CROSS)
    sol = load_solution(CROSS_SOL, sc)
    zones = runtime_zones(sc)
    motions = {r.name: robot_motion(sc, sol, i) for i, r in enumerate(sc.robots)}
    bound = worst_case_waiting(zones, motions, braking=braking_of(sc))
    res = run(CROSS, CROSS_SOL, duration, speedup=speedup, log=tmp_path / "run.jsonl")
    central = supervise(sc, motions, duration, zones=zones)
    exact = simulate(sc, central.trajectories, duration)
    assert res.exit_codes == {"a": 0, "b": 0}
    assert not res.collisions
    for r in sc.robots:
        agent = res.agents[r.name]
        assert agent is not None
        L = r.path.length
        laps = (agent["s"] - r.start) / L
        laps_central = (float(central.trajectories[r.name].s[-1]) - r.start) / L
        assert laps > 20
        # Time lost per lap (waiting + braking + restart, the delay behind the plan) never
        # exceeds the worst case computed on the same zone table and motions.
        assert max(agent["lap_lost"]) <= bound[r.name]
        assert max(agent["lap_wait"]) <= bound[r.name]
        # Laps within 1 % (issue 11). Measured +0.01 % (a) and +0.10 % (b), the same at x3
        # and x10, idle or beside two busy processes: hand-overs cost no wall-clock latency
        # (stamped grants, clock held at a zone); what is left is the central model's
        # equivalent stop against the runtime's braking in 0.01 s steps (docs/runtime.md).
        # Without the look-back (--lookback 0) it was -0.7 % / -0.8 %, -1.5 % under load.
        assert laps == pytest.approx(laps_central, rel=0.01)
        assert agent["max_tracking_error"] < agent["tracking_margin"]
    # The monitor's field (from the poses) within 5 % of the exact central simulation.
    assert res.summary["peak_field"] == pytest.approx(exact.peak_field, rel=0.05)
    for v in res.summary["min_separation"].values():
        assert v["distance"] > v["clearance"]
