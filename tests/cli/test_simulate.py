"""``persimon simulate`` through typer's CliRunner: outputs, options, errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from persimon.cli import app

SCENARIO = {
    "points": {"xy": [[2.0, 0.3], [4.0, 2.0], [2.0, 3.7], [0.3, 2.0]], "production": 0.1},
    "robots": [{
        "name": "r1",
        "path": {"waypoints": [[0, 0], [4, 0], [4, 4], [0, 4]]},  # L = 16 m
        "footprint": {"radius": 0.8},
        "consumption": 2.0,
        "speed": {"min": 0.1, "max": 1.0},
        "basis": {"kind": "rectangular", "count": 4},
    }],
}
# A hand-written profile: only name/breakpoints/speed; 1 m/s everywhere -> T = 16 s.
SOLUTION = {"robots": [{"name": "r1", "breakpoints": [0, 8, 16], "speed": [1.0, 1.0]}]}


@pytest.fixture
def files(tmp_path: Path) -> Path:
    (tmp_path / "sc.yaml").write_text(yaml.safe_dump(SCENARIO))
    (tmp_path / "sol.json").write_text(json.dumps(SOLUTION))
    return tmp_path


def _run(*args: str):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(app, ["simulate", *args])


def test_writes_the_documented_output(files: Path) -> None:
    out = files / "sim.json"
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"),
               "--duration", "160", "-o", str(out))
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["duration"] == 160.0
    assert len(doc["times"]) >= 200
    assert len(doc["max_field"]) == len(doc["times"])
    assert len(doc["final_field"]) == 4
    assert len(doc["peak_per_point"]) == 4
    assert doc["peak_field"] == pytest.approx(max(doc["peak_per_point"]))
    assert doc["robots"][0]["name"] == "r1"
    tr = doc["robots"][0]["trajectory"]
    assert tr["t"][0] == 0.0
    assert tr["s"][-1] == pytest.approx(160.0)
    # each point (one arc of about 1.6 m at 1 m/s) peaks at p (T - tau) < 0.1 * 16
    assert 1.3 < doc["peak_field"] < 1.6
    assert "peak field" in res.output


def test_options_initial_true_random_npz(files: Path) -> None:
    (files / "z0.csv").write_text("field\n5\n0\n0\n1\n")
    out = files / "sim.json"
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"),
               "--duration", "40", "-o", str(out), "--initial-field", str(files / "z0.csv"),
               "--true-production", "scale:1.5", "--random-production", "20", "--seed", "4",
               "--npz", str(files / "sim.npz"), "--samples", "300")
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert len(doc["times"]) == 300
    assert doc["peak_per_point"][0] >= 5.0
    assert doc["metadata"]["seed"] == 4
    assert doc["events"]["deposits"] > 0
    with np.load(files / "sim.npz") as z:
        np.testing.assert_allclose(z["final_field"], doc["final_field"])
    again = files / "again.json"
    _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"), "--duration", "40",
         "-o", str(again), "--initial-field", str(files / "z0.csv"), "--true-production",
         "scale:1.5", "--random-production", "20", "--seed", "4", "--samples", "300")
    assert json.loads(again.read_text())["final_field"] == doc["final_field"]


@pytest.mark.parametrize(("extra", "message"), [
    (["--duration", "-1"], "--duration must be a time > 0"),
    (["--duration", "10", "--samples", "50"], "--samples must be >= 200"),
    (["--duration", "10", "--initial-field", "nope.csv"], "--initial-field nope.csv: not found"),
    (["--duration", "10", "--true-production", "scale:x"], "scale needs a number"),
    (["--duration", "10", "--initial-field", "-2"], "initial field at points[0]"),
])
def test_bad_inputs_exit_2_and_write_nothing(files: Path, extra: list[str], message: str,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(files)
    out = files / "sim.json"
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"), "-o", str(out),
               *extra)
    assert res.exit_code == 2, res.output
    assert message in res.stderr
    assert not out.exists()


def test_solution_for_another_path_is_rejected(files: Path) -> None:
    (files / "bad.json").write_text(json.dumps(
        {"robots": [{"name": "r1", "breakpoints": [0, 10], "speed": [1.0]}]}))
    out = files / "sim.json"
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "bad.json"),
               "--duration", "10", "-o", str(out))
    assert res.exit_code == 2
    assert "persimon: error:" in res.stderr
    assert not out.exists()


def test_avoid_collisions_adds_stops_and_distances(files: Path) -> None:
    pytest.importorskip("persimon.avoidance")
    sc = json.loads(json.dumps(SCENARIO))
    sc["robots"].append({**sc["robots"][0], "name": "r2", "start": 8.0,
                         "path": {"waypoints": [[2, -1], [6, -1], [6, 3], [2, 3]]}})
    (files / "two.yaml").write_text(yaml.safe_dump(sc))
    sol = {"robots": [SOLUTION["robots"][0],
                      {"name": "r2", "breakpoints": [0, 16], "speed": [0.7]}]}
    (files / "two.json").write_text(json.dumps(sol))
    out = files / "sim.json"
    res = _run(str(files / "two.yaml"), "--solution", str(files / "two.json"),
               "--duration", "100", "-o", str(out), "--avoid-collisions")
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    for robot in doc["robots"]:
        assert "stops" in robot
        assert "min_distance" in robot


def test_unwritable_npz_folder_exits_2_and_writes_no_json(files: Path) -> None:
    out = files / "sim.json"
    (files / "blocker").write_text("")
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"),
               "--duration", "20", "-o", str(out), "--npz", str(files / "blocker" / "s.npz"),
               "--no-progress")
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("persimon: error: --npz ")
    assert "blocker is a file, not a folder" in res.stderr
    assert res.stderr.count("\n") == 1
    assert not out.exists()


def test_unwritable_output_exits_2_without_traceback(files: Path) -> None:
    (files / "blocker").write_text("")
    out = files / "blocker" / "sim.json"
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"),
               "--duration", "20", "-o", str(out), "--no-progress")
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("persimon: error: --output ")
    assert "blocker is a file, not a folder" in res.stderr
    assert res.stderr.count("\n") == 1


def test_seed_without_random_production_is_refused(files: Path) -> None:
    out = files / "sim.json"
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"),
               "--duration", "20", "-o", str(out), "--seed", "5", "--no-progress")
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("persimon: error: --seed 5 needs --random-production")
    assert not out.exists()


def test_snapshots_keeps_the_whole_field_at_evenly_spaced_times(files: Path) -> None:
    # Without it a random-production run could never be animated or plotted at a time.
    out = files / "sim.json"
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"),
               "--duration", "160", "-o", str(out), "--snapshots", "5",
               "--random-production", "3", "--seed", "2", "--no-progress")
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["snapshot_times"] == [0.0, 40.0, 80.0, 120.0, 160.0]
    assert np.shape(doc["snapshots"]) == (5, 4)
    np.testing.assert_allclose(doc["snapshots"][-1], doc["final_field"], rtol=0, atol=1e-12)
    bad = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"),
               "--duration", "160", "-o", str(files / "b.json"), "--snapshots", "1")
    assert bad.exit_code == 2
    assert "--snapshots must be 0 (none) or >= 2" in bad.stderr
