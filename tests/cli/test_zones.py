"""``persimon zones``: the zone file, exit codes, one-line errors, nothing written on error."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from persimon.avoidance import find_zones, zones_from_json
from persimon.cli import app
from persimon.scenario import load_scenario

CROSSING = """\
points:
  xy: [[0, -4], [0, 2]]
  production: 0.05
robots:
  - name: a
    path: {waypoints: [[-10, 0], [10, 0], [10, -20], [-10, -20]]}
    footprint: {radius: 1.0}
    consumption: 1.0
    speed: {min: 0.5, max: 1.0}
    basis: {kind: rectangular, count: 8}
  - name: b
    path: {waypoints: [[0, -5], [0, 5], [20, 5], [20, -5]]}
    footprint: {radius: 3.0}
    consumption: 1.0
    speed: {min: 0.5, max: 1.0}
    basis: {kind: rectangular, count: 8}
avoidance: {safety_distance: 0.1}
"""


def _run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.stdout, result.stderr


def test_zones_writes_the_table(tmp_path: Path) -> None:
    sc_path = tmp_path / "s.yaml"
    sc_path.write_text(CROSSING, encoding="utf-8")
    out = tmp_path / "zones.json"
    code, stdout, stderr = _run("zones", str(sc_path), "-o", str(out))
    assert code == 0, stderr
    doc = json.loads(out.read_text(encoding="utf-8"))
    # perpendicular crossings, clearance 0.2 + 0.2 + 0.1: zone [9.5, 10.5] on a, stop 8.9
    assert doc["clearance"] == [{"robots": ["a", "b"], "distance": 0.5}]
    first = doc["zones"][0]["robots"][0]
    assert (first["name"], first["entry"], first["exit"]) == ("a", 9.5, 10.5)
    assert abs(first["stop"] - 8.9) < 1e-12
    assert zones_from_json(doc) == find_zones(load_scenario(sc_path))
    assert "2 collision zones" in stdout


def test_zones_with_a_solution_reports_the_guarantee(tmp_path: Path) -> None:
    sc_path = tmp_path / "s.yaml"
    sc_path.write_text(CROSSING, encoding="utf-8")
    sol = tmp_path / "sol.json"
    sol.write_text(json.dumps({"robots": [
        {"name": "a", "breakpoints": [0.0, 80.0], "speed": [1.0]},
        {"name": "b", "breakpoints": [0.0, 60.0], "speed": [1.0]},
    ]}), encoding="utf-8")
    out = tmp_path / "zones.json"
    code, stdout, stderr = _run("zones", str(sc_path), "-o", str(out), "--solution", str(sol))
    assert code == 0, stderr
    g = json.loads(out.read_text(encoding="utf-8"))["guarantee"]
    # two zones; braking/restart at the scenario's 1 m/s² from 1 m/s: D' = 0.5 m. The other
    # robot holds each for (0.6 + 1.0) m / 1 m/s + max(D'/v, v/2a) = 2.1 s, plus a's own
    # losses D'/v + v/2a = 1 s: 3.1 s per zone, 6.2 s per lap
    assert abs(g["waiting_per_lap"]["a"] - 6.2) < 1e-9
    assert g["margin"] < g["nominal_margin"]
    assert "worst-case waiting per lap" in stdout


def test_zones_bad_input_exit_2_and_nothing_written(tmp_path: Path) -> None:
    out = tmp_path / "zones.json"
    bad = tmp_path / "bad.yaml"
    bad.write_text(CROSSING.replace("safety_distance: 0.1", "safety_distance: -1"),
                   encoding="utf-8")
    code, _, stderr = _run("zones", str(bad), "-o", str(out))
    assert code == 2
    assert stderr.startswith("persimon: error:")
    assert "safety_distance" in stderr
    assert len(stderr.strip().splitlines()) == 1
    assert not out.exists()

    good = tmp_path / "s.yaml"
    good.write_text(CROSSING, encoding="utf-8")
    code, _, stderr = _run("zones", str(good), "-o", str(out), "--policy", "lottery")
    assert code == 2
    assert "--policy must be one of fcfs, tightest-margin" in stderr
    assert not out.exists()


def test_zones_whole_loop_conflict_exit_2(tmp_path: Path) -> None:
    text = CROSSING.replace("[[0, -5], [0, 5], [20, 5], [20, -5]]",
                            "[[-10, 0.3], [10, 0.3], [10, -19.7], [-10, -19.7]]")
    p = tmp_path / "s.yaml"
    p.write_text(text, encoding="utf-8")
    out = tmp_path / "zones.json"
    code, _, stderr = _run("zones", str(p), "-o", str(out))
    assert code == 2
    assert "whole loop" in stderr
    assert not out.exists()
