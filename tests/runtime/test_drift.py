"""Phase drift of a synchronised plan (issue 13 §6): agents share the start epoch, the monitor
measures each robot's arc length against the plan's ``s(t)`` at the same scenario time.

The plan comes from ``persimon solve --objective minmax`` on two crossing circles (data/sync.yaml:
one speed per robot, so the plan is drivable exactly). The oracles are independent of the
runtime: the central supervisor on the same zone table (the only stops an undisturbed robot
may make) and the kinematics of a forced stop.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from persimon.avoidance import braking_of, supervise
from persimon.cli import app
from persimon.controllers import load_solution, with_solution_starts
from persimon.runtime import phase_drift, read_log, robot_motion, run, runtime_zones
from persimon.runtime._report import report_table
from persimon.scenario import load_scenario

DATA = Path(__file__).parent / "data"


def test_phase_drift_wraps_to_half_a_lap() -> None:
    # L = 10: 0.5 ahead, 9.5 ahead = 0.5 behind, exactly a lap behind = in phase, -5 -> -5.
    assert phase_drift([10.5, 19.5, 0.0, 5.0], [10.0, 10.0, 10.0, 10.0], 10.0).tolist() == [
        0.5, -0.5, 0.0, -5.0]


@pytest.mark.network
@pytest.mark.timeout(120)
def test_drift_stays_small_until_a_disturbance_shows_up_as_drift(tmp_path: Path) -> None:
    scen = DATA / "sync.yaml"
    sol_path = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(scen), "-o", str(sol_path), "--objective",
                                   "minmax"])
    assert res.exit_code == 0, res.output
    assert json.loads(sol_path.read_text())["schedule"] == "synchronised"
    duration, t_stop, hold = 60.0, 40.0, 3.0
    run_res = run(scen, sol_path, duration, speedup=10.0, log=tmp_path / "run.jsonl",
                  agent_args=["--request-lead", "0.05"],
                  robot_args={"a": ["--stop-at", f"{t_stop},{hold}"]})
    assert not run_res.collisions
    sc = load_scenario(scen)
    sol = load_solution(sol_path, sc)
    sc = with_solution_starts(sc, sol)
    speed = {r.name: r.path.length / sol.robots[i].profile.period
             for i, r in enumerate(sc.robots)}   # one cell: constant speed L / T_r
    # Undisturbed (before a's stop): a robot moves behind its plan only where the central
    # supervisor on the same zones stops it (by its stop time, at its speed), plus one 0.01 s
    # step of decision at most.
    motions = {r.name: robot_motion(sc, sol, i) for i, r in enumerate(sc.robots)}
    central = supervise(sc, motions, t_stop, zones=runtime_zones(sc))
    drift: dict[str, list[tuple[float, float]]] = {"a": [], "b": []}
    for rec in read_log(tmp_path / "run.jsonl"):
        if rec["type"] == "pose":
            drift[rec["robot"]] += list(zip(rec["t"], rec["drift"], strict=True))
    for n in ("a", "b"):
        before = [abs(d) for t, d in drift[n] if t < t_stop]
        assert len(before) > 300
        assert max(before) <= speed[n] * (central.stop_time(n) + 0.01) + 1e-9
    # The stop: braking from v at d to rest, 3 s at rest, back to v at a, costs
    # 3 + v/(2d) + v/(2a) s (constant-acceleration kinematics), so a ends at least v times
    # that behind its plan; more if the late robot then waits at a zone.
    b = braking_of(sc)["a"]
    v = speed["a"]
    lost = hold + v / (2 * b.deceleration) + v / (2 * b.acceleration)
    summary = run_res.summary["phase_drift"]
    assert summary["a"]["final"] <= -v * lost + 0.01
    # The monitor's drift (poses against the plan) is the agent's own delay, at its speed.
    agent = run_res.agents["a"]
    assert agent is not None
    assert summary["a"]["final"] == pytest.approx(-v * agent["delay"], abs=0.01)
    assert summary["a"]["max"] == pytest.approx(abs(summary["a"]["final"]), abs=0.01)
    # The run's table shows it.
    out = io.StringIO()
    Console(file=out, width=200).print(report_table(run_res.summary, 1.0))
    assert "phase drift max / final m" in out.getvalue()
    assert f"{summary['a']['max']:.3f}" in out.getvalue()
