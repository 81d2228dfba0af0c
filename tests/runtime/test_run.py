"""persimon run end to end: 3 agents on crossing paths, the log, replay, the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from persimon.avoidance import supervise
from persimon.controllers import load_solution
from persimon.runtime import read_log, replay_log, run, runtime_zones
from persimon.scenario import load_scenario
from persimon.sim import load_simulation, simulate

DATA = Path(__file__).parent / "data"
TRIANGLE, TRIANGLE_SOL = DATA / "triangle.yaml", DATA / "triangle_solution.json"
CHAIN, CHAIN_SOL = DATA / "chain.yaml", DATA / "chain_solution.json"


@pytest.mark.network
@pytest.mark.timeout(120)
def test_three_agents_crossing_many_laps(tmp_path: Path) -> None:
    """The issue's acceptance run, shortened: 3 robots sharing one 3-way zone, 600 s at x50."""
    duration = 600.0
    log = tmp_path / "run.jsonl"
    # x50: a 0.05 wall s request lead is 2.5 simulated s (the default 0.3 would be 15 s, and
    # the order of requests would drift from the central one); a 1 wall s look-back absorbs
    # a loaded machine's stalls of the waiting agents (50 simulated s at x50).
    res = run(TRIANGLE, TRIANGLE_SOL, duration, speedup=50.0, log=log,
              agent_args=["--request-lead", "0.05", "--lookback", "1.0"])
    s = res.summary
    assert res.exit_codes == {"a": 0, "b": 0, "c": 0}
    # No collision: every pair stayed farther apart than its clearance.
    assert not res.collisions
    for v in s["min_separation"].values():
        assert v["distance"] > v["clearance"]
    # No deadlock: the LP periods are about 21 s, so ~28 laps undisturbed; waiting at the
    # shared zone costs a good part of that (each robot is in it ~45 % of a lap).
    for n in "abc":
        assert res.agents[n]["laps"] > 12
        assert res.agents[n]["max_tracking_error"] < 0.05
    # The field from the actual poses is bounded: the second half adds nothing like a trend.
    sim = replay_log(log)
    half = sim.times > duration / 2
    assert sim.max_field[half].max() < 1.3 * sim.max_field[~half].max()
    # Comparable to the exact simulation of the same controllers under the centralised
    # stop-and-go supervisor on the same zones (measured ratio about 1.3).
    sc = load_scenario(TRIANGLE)
    profiles = {r.name: r.profile for r in load_solution(TRIANGLE_SOL, sc).robots}
    sup = supervise(sc, profiles, duration, zones=runtime_zones(sc))
    exact = simulate(sc, sup.trajectories, duration)
    assert 0.5 * exact.peak_field < sim.peak_field < 2.0 * exact.peak_field
    # Independent check of the monitor's field: the exact event-driven simulator along the
    # robots' logged reference s(t) agrees with the field integrated from their poses.
    t_end = min(tr.t_end for tr in sim.trajectories) - 1.0
    t0 = max(tr.t0 for tr in sim.trajectories)
    along = simulate(sc, dict(zip(sim.robot_names, sim.trajectories, strict=True)), t_end - t0)
    assert along.peak_field == pytest.approx(sim.peak_field, rel=0.05)


def test_replay_keys_match_the_simulation_file(tmp_path: Path) -> None:
    # A hand-made log: robot a stands at (0, 0) for 10 s, b and c far away. Point 0 (0, 0) is
    # in a's footprint (radius 1): rate 0.1 − 2 < 0, the field stays 0. Point 5 (−1.5, 0) is
    # 1.5 m from a, uncovered: the field grows at 0.1 /s to 1.0 at t = 10 s.
    sc = load_scenario(CHAIN)
    log = tmp_path / "hand.jsonl"
    t = list(np.arange(0.0, 10.01, 0.1))
    recs = [{"type": "header", "format": "persimon-runtime-log", "version": 1,
             "robots": ["a", "b", "c"], "speedup": 1.0, "duration": 10.0, "dt": 0.05,
             "scenario": str(CHAIN)}]
    for name, x in (("a", 0.0), ("b", 20.0), ("c", 40.0)):
        recs.append({"type": "pose", "robot": name, "inc": 1, "t": t, "x": [x] * len(t),
                     "y": [0.0] * len(t), "theta": [0.0] * len(t), "s": [0.0] * len(t),
                     "err": [0.0] * len(t)})
    log.write_text("\n".join(json.dumps(r) for r in recs) + "\n", encoding="utf-8")
    sim = replay_log(log, sc)
    assert sim.final_field[0] == 0.0
    assert sim.final_field[5] == pytest.approx(0.1 * 10.0)
    out = tmp_path / "sim.json"
    from persimon.sim import write_simulation

    write_simulation(out, sim)
    doc = json.loads(out.read_text())
    for key in ("duration", "peak_field", "final_field", "peak_per_point", "times",
                "max_field", "robots"):
        assert key in doc
    assert set(doc["robots"][0]["trajectory"]) >= {"t", "s"}
    assert load_simulation(out).peak_field == pytest.approx(1.0)
    # Field snapshots from the poses are kept, so the animation does not re-run the
    # simulator (whose references would not reproduce a field from actual poses).
    from persimon.plotting import ensure_snapshots

    assert ensure_snapshots(sc, sim) is sim
    assert sim.snapshots.shape == (121, 9)
    np.testing.assert_allclose(sim.snapshots[-1], sim.final_field)


def test_replay_rejects_a_file_that_is_not_a_log(tmp_path: Path) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"type": "pose"}\n', encoding="utf-8")
    out = tmp_path / "out.json"
    p = subprocess.run([sys.executable, "-m", "persimon", "replay", str(bad), "-o", str(out)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert "the first record must be the header" in p.stderr
    assert not out.exists()


def test_agent_rejects_an_unknown_robot() -> None:
    p = subprocess.run([sys.executable, "-m", "persimon", "agent", str(CHAIN), "--solution",
                        str(CHAIN_SOL), "--robot", "zz"], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2
    assert p.stderr.strip() == ("persimon: error: --robot 'zz' is not a robot of the scenario "
                                "(robots: a, b, c)")


@pytest.mark.network
@pytest.mark.timeout(90)
def test_run_cli_writes_log_and_replay(tmp_path: Path) -> None:
    log, rep = tmp_path / "run.jsonl", tmp_path / "replay.json"
    p = subprocess.run([sys.executable, "-m", "persimon", "run", str(CHAIN), "--solution",
                        str(CHAIN_SOL), "--duration", "60", "--speedup", "30", "--log",
                        str(log), "--replay-out", str(rep), "--no-live"],
                       capture_output=True, text=True, timeout=80)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "min separation a-b" in p.stdout
    types = {r["type"] for r in read_log(log)}
    assert types >= {"header", "start", "pose", "field", "event", "summary"}
    sim = load_simulation(rep)
    assert sim.method == "runtime"
    assert sim.robot_names == ("a", "b", "c")


@pytest.mark.timeout(60)
@pytest.mark.parametrize("which", ["--log", "--replay-out"])
def test_run_with_an_unwritable_output_exits_2_at_once(tmp_path: Path, which: str) -> None:
    # A plain file where a folder should be. The log used to be opened after the monitor's
    # Zenoh session: the OSError was a traceback and the open session kept the process alive.
    (tmp_path / "blocker").write_text("")
    bad = tmp_path / "blocker" / ("out.jsonl" if which == "--log" else "out.json")
    log = bad if which == "--log" else tmp_path / "run.jsonl"
    extra = [] if which == "--log" else ["--replay-out", str(bad)]
    p = subprocess.run([sys.executable, "-m", "persimon", "run", str(CHAIN), "--solution",
                        str(CHAIN_SOL), "--duration", "5", "--log", str(log), *extra,
                        "--no-live"], capture_output=True, text=True, timeout=30)
    assert p.returncode == 2, p.stderr
    assert p.stderr.startswith(f"persimon: error: {which} ")
    assert "blocker is a file, not a folder" in p.stderr
    assert p.stderr.count("\n") == 1
    assert not (tmp_path / "run.jsonl").exists()


@pytest.mark.network
@pytest.mark.timeout(90)
def test_run_reports_every_breach_and_exits_6(tmp_path: Path) -> None:
    # data/square.yaml: a unicycle at 1 m/s cuts the square's 90° corners by ~0.2 m (the
    # bound stated in tests/runtime/test_tracking.py), beyond the 0.05 m zone margin.
    log = tmp_path / "run.jsonl"
    p = subprocess.run([sys.executable, "-m", "persimon", "run", str(DATA / "square.yaml"),
                        "--solution", str(DATA / "square_solution.json"), "--duration", "20",
                        "--speedup", "20", "--log", str(log), "--no-live"],
                       capture_output=True, text=True, timeout=80)
    assert p.returncode == 6, p.stderr
    assert "breach: a: tracking error" in p.stdout
    assert "track err / margin m" in p.stdout  # the per-robot table
    assert p.stderr.startswith("persimon: error: 1 breach(es)")
    [summary] = [r for r in read_log(log) if r["type"] == "summary"]
    assert summary["breaches"] == [b for b in summary["breaches"] if b.startswith("a: tracking")]
    row = summary["robots"]["a"]
    assert 0.05 < row["max_tracking_error"] < 0.25
    assert row["tracking_margin"] == 0.05
