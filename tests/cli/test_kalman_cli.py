"""``persimon solve/simulate`` on a Kalman scenario, end to end through the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import yaml

DOC = {
    "points": {"xy": [[2.0, 0.0], [0.5, 0.2]], "production": 0.0},
    "robots": [{"name": "r", "path": {"waypoints": [[0, 0], [4, 0], [4, 4], [0, 4]]},
                "footprint": {"radius": 1.0}, "consumption": 1.0,
                "speed": {"min": 0.1, "max": 1.0}, "basis": {"kind": "rectangular", "count": 16}}],
    "field": {"model": "kalman", "process_noise": [1.0, 0.2], "measurement_noise": 100.0},
}


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "persimon", *args], capture_output=True,
                          text=True, timeout=120, check=False)


def test_solve_and_simulate(tmp_path: Path) -> None:
    scen = tmp_path / "k.yaml"
    scen.write_text(yaml.safe_dump(DOC))
    sol = tmp_path / "sol.json"
    p = _run("solve", str(scen), "-o", str(sol))
    assert p.returncode == 0, p.stderr
    assert "certified steady-state variance peak" in p.stdout
    doc = json.loads(sol.read_text())
    assert doc["objective"] == "variance"
    peak = doc["predicted_max_field"]
    sim = tmp_path / "sim.json"
    p = _run("simulate", str(scen), "--solution", str(sol), "--duration", "2000", "-o", str(sim))
    assert p.returncode == 0, p.stderr
    out = json.loads(sim.read_text())
    assert out["peak_field"] <= peak * (1 + 1e-12)
    assert abs(out["peak_field"] - peak) <= 1e-7 * peak


def test_wrong_objective_and_options(tmp_path: Path) -> None:
    scen = tmp_path / "k.yaml"
    scen.write_text(yaml.safe_dump(DOC))
    for extra, text in ((["--objective", "margin"], "does not apply"),
                        (["--avoid-collisions"], "apply to the linear field")):
        p = _run("solve", str(scen), "-o", str(tmp_path / "s.json"), *extra)
        assert p.returncode == 2
        assert p.stderr.startswith("persimon: error:")
        assert text in p.stderr
        assert not (tmp_path / "s.json").exists()
    lin = dict(DOC)
    del lin["field"]
    (tmp_path / "l.yaml").write_text(yaml.safe_dump(lin))
    p = _run("solve", str(tmp_path / "l.yaml"), "-o", str(tmp_path / "s.json"),
             "--objective", "variance")
    assert p.returncode == 2
    assert "variance needs field.model: kalman" in p.stderr


LINEAR = {
    "points": {"xy": [[2.0, 0.0], [0.5, 0.2], [3.6, 2.0]], "production": [0.05, 0.02, 0.03]},
    "robots": [{"name": "r", "path": {"waypoints": [[0, 0], [4, 0], [4, 4], [0, 4]]},
                "footprint": {"radius": 1.0}, "consumption": 1.0,
                "speed": {"min": 0.1, "max": 1.0}, "basis": {"kind": "rectangular", "count": 16}}],
}


def test_simulate_adaptive_cli(tmp_path: Path) -> None:
    scen = tmp_path / "s.yaml"
    scen.write_text(yaml.safe_dump(LINEAR))
    out = tmp_path / "a.json"
    p = _run("simulate", str(scen), "--adaptive", "--prior", "scale:0.8", "--duration", "400",
             "--true-production", "scale:1.1", "-o", str(out))
    assert p.returncode == 0, p.stderr
    md = json.loads(out.read_text())["metadata"]["adaptive"]
    est = md["estimates"][-1]
    # every point has an uncovered gap: learnt exactly (noise-free)
    assert max(abs(e - 1.1 * q) for e, q in zip(est, LINEAR["points"]["production"],
                                                strict=True)) < 1e-9
    assert "re-plans" in p.stdout
    for extra, text in ((["--prior", "scale:1"], "needs --adaptive"),
                        (["--adaptive"], "needs --prior"),
                        (["--adaptive", "--prior", "scale:1", "--random-production", "2"],
                         "cannot be combined"),
                        (["--adaptive", "--prior", "scale:x"], "scale:K needs a number"),
                        (["--adaptive", "--prior", "scale:1", "--forgetting", "0"],
                         "--forgetting must be in (0, 1]")):
        bad = tmp_path / "b.json"
        p = _run("simulate", str(scen), "--duration", "100", "-o", str(bad), *extra)
        assert p.returncode == 2, (extra, p.stderr)
        assert p.stderr.startswith("persimon: error:")
        assert text in p.stderr, p.stderr
        assert not bad.exists()


def test_two_robots_solve_synchronised_and_simulate(tmp_path: Path) -> None:
    from tests.controllers.test_kalman_sync import _crossing_circles

    scen = tmp_path / "two.yaml"
    scen.write_text(yaml.safe_dump(_crossing_circles(8)))
    sol = tmp_path / "sol.json"
    p = _run("solve", str(scen), "-o", str(sol), "--objective", "variance")
    assert p.returncode == 0, p.stderr
    assert "the linear field's minmax controller" in " ".join(p.stdout.split())
    doc = json.loads(sol.read_text())
    assert doc["objective"] == "variance"
    assert doc["schedule"] == "synchronised"
    peak, T = doc["predicted_max_field"], doc["period"]
    sim = tmp_path / "sim.json"
    # From zero variance the run tends to the certified periodic peak from below.
    p = _run("simulate", str(scen), "--solution", str(sol), "--duration", str(60 * T),
             "-o", str(sim))
    assert p.returncode == 0, p.stderr
    out = json.loads(sim.read_text())
    assert out["peak_field"] <= peak * (1 + 1e-12)
    assert abs(out["peak_field"] - peak) <= 1e-7 * peak


def test_simulate_adaptive_warm_start_cli(tmp_path: Path) -> None:
    scen = tmp_path / "s.yaml"
    scen.write_text(yaml.safe_dump(LINEAR))
    out = tmp_path / "a.json"
    p = _run("simulate", str(scen), "--adaptive", "--prior", "scale:0.8", "--duration", "400",
             "--warm-start", "-o", str(out))
    assert p.returncode == 0, p.stderr
    md = json.loads(out.read_text())["metadata"]["adaptive"]
    assert md["warm_start"] is True
    assert all(r["lp_iterations"] for r in md["replans"][1:])
    p = _run("simulate", str(scen), "--duration", "400", "--warm-start", "-o", str(out))
    assert p.returncode == 2
    assert "--warm-start needs --adaptive" in p.stderr


def test_acceleration_limits_are_refused_not_ignored(tmp_path: Path) -> None:
    # The variance plans are cell profiles: with limits the robot could not drive them, so
    # solve refuses (exit 2, one line naming the robot) rather than plan without the limits.
    doc = json.loads(json.dumps(DOC))
    doc["robots"][0]["speed"].update({"max_accel": 0.5, "max_decel": 0.5})
    scen = tmp_path / "k.yaml"
    scen.write_text(yaml.safe_dump(doc))
    p = _run("solve", str(scen), "-o", str(tmp_path / "s.json"))
    assert p.returncode == 2, p.stdout
    assert p.stderr.startswith("persimon: error: --objective variance does not plan accel")
    assert ": r;" in p.stderr
    assert p.stderr.count("\n") == 1
    assert not (tmp_path / "s.json").exists()
