"""Simulation on the drivable motion: the v/a output contract, --from-rest, exact event times."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from persimon.cli import app
from persimon.motion import DrivableProfile, SpeedProfile, Trajectory
from persimon.scenario import scenario_from_dict
from persimon.sim import simulate, simulate_fixed_step

SCENARIO = {
    "points": {"xy": [[2.0, 0.3], [4.0, 2.0], [2.0, 3.7], [0.3, 2.0]], "production": 0.1},
    "robots": [{
        "name": "r1",
        "path": {"waypoints": [[0, 0], [4, 0], [4, 4], [0, 4]]},  # L = 16 m
        "footprint": {"radius": 0.8},
        "consumption": 2.0,
        "speed": {"min": 0.1, "max": 1.0, "max_accel": 0.5, "max_decel": 0.25},
        "basis": {"kind": "rectangular", "count": 4},
    }],
}
# Cells of 0.2 and 1.0 m/s: with a = 0.5, d = 0.25 each boundary carries a ramp.
SOLUTION = {"robots": [{
    "name": "r1", "breakpoints": [0, 4, 8, 12, 16], "speed": [0.2, 1.0, 0.4, 1.0],
    "max_accel": [0.5, 0.5, 0.5, 0.5], "max_decel": [0.25, 0.25, 0.25, 0.25],
}]}


def _run(*args: str):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(app, ["simulate", *args])


@pytest.fixture
def files(tmp_path: Path) -> Path:
    (tmp_path / "sc.yaml").write_text(yaml.safe_dump(SCENARIO))
    (tmp_path / "sol.json").write_text(json.dumps(SOLUTION))
    free = copy.deepcopy(SOLUTION)
    for r in free["robots"]:
        del r["max_accel"], r["max_decel"]
    (tmp_path / "free.json").write_text(json.dumps(free))
    return tmp_path


def _arrays(path: Path) -> tuple[np.ndarray, ...]:
    tr = json.loads(path.read_text())["robots"][0]["trajectory"]
    return tuple(np.asarray(tr[k], dtype=float) for k in ("t", "s", "v", "a"))


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_output_contract_from_the_written_file(files: Path, suffix: str) -> None:
    out = files / f"sim{suffix}"
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"),
               "--duration", "100", "-o", str(out))
    assert res.exit_code == 0, res.output
    if suffix == ".npz":
        with np.load(out) as z:
            t, s, v, a = (z[f"robot0_{k}"] for k in ("t", "s", "v", "a"))
    else:
        t, s, v, a = _arrays(out)
    dt = np.diff(t)
    np.testing.assert_allclose(s[1:], s[:-1] + v[:-1] * dt + 0.5 * a[:-1] * dt**2, atol=1e-9)
    np.testing.assert_allclose(v[1:], v[:-1] + a[:-1] * dt, atol=1e-9)  # limited: continuous
    assert a.max() <= 0.5 + 1e-12
    assert a.min() >= -0.25 - 1e-12
    assert a.max() == pytest.approx(0.5)  # the ramps are really there
    # at t = 0 the robot is in its periodic motion: s = 0 starts the 0.2 m/s cell, which the
    # last cell (1 m/s) brakes down to before the loop closes, so v_d(0) = 0.2
    assert v[0] == pytest.approx(0.2)


def test_without_limits_a_is_zero_and_v_jumps(files: Path) -> None:
    out = files / "free_sim.json"
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "free.json"),
               "--duration", "100", "-o", str(out))
    assert res.exit_code == 0, res.output
    t, s, v, a = _arrays(out)
    assert np.all(a == 0.0)
    dt = np.diff(t)
    np.testing.assert_allclose(s[1:], s[:-1] + v[:-1] * dt, atol=1e-9)
    assert np.max(np.abs(np.diff(v))) == pytest.approx(0.8)  # 0.2 -> 1.0 instantly


def test_from_rest_ramps_up(files: Path) -> None:
    out = files / "rest.json"
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"),
               "--duration", "100", "--from-rest", "-o", str(out))
    assert res.exit_code == 0, res.output
    t, s, v, a = _arrays(out)
    assert v[0] == 0.0
    # from rest at a = 0.5 the 0.2 m/s cell speed is reached after 0.4 s and 0.04 m
    assert a[0] == pytest.approx(0.5)
    assert t[1] == pytest.approx(0.4)
    assert s[1] == pytest.approx(0.04)
    dt = np.diff(t)
    np.testing.assert_allclose(v[1:], v[:-1] + a[:-1] * dt, atol=1e-9)
    np.testing.assert_allclose(s[1:], s[:-1] + v[:-1] * dt + 0.5 * a[:-1] * dt**2, atol=1e-9)


def test_from_rest_with_avoidance_is_refused(files: Path) -> None:
    res = _run(str(files / "sc.yaml"), "--solution", str(files / "sol.json"), "--duration",
               "10", "--from-rest", "--avoid-collisions", "-o", str(files / "x.json"))
    assert res.exit_code == 2
    assert "--from-rest" in res.output
    assert not (files / "x.json").exists()


def test_event_times_on_ramps_match_fixed_step() -> None:
    # The exact simulator inverts the quadratic s(t) for entry/exit times; the fixed-step
    # integrator only evaluates s(t) forward. Euler with dt = 1e-3 s is within p·dt of it.
    sc = scenario_from_dict(SCENARIO)
    prof = DrivableProfile(SpeedProfile([0, 4, 8, 12, 16], [0.2, 1.0, 0.4, 1.0]), 0.5, 0.25)
    L = sc.robots[0].length
    drv = DrivableProfile(SpeedProfile([0, 4, 8, 12, L], [0.2, 1.0, 0.4, 1.0]), 0.5, 0.25)
    assert drv.period == pytest.approx(prof.period, rel=1e-9)
    tr = Trajectory.from_profile(drv, 0.0, 120.0)
    exact = simulate(sc, [tr], 120.0)
    c = np.stack([np.asarray(r.consumption) for r in sc.robots])
    fixed = simulate_fixed_step(sc.coverage(), c, sc.points.production, [tr], 120.0, dt=1e-3)
    np.testing.assert_allclose(exact.final_field, fixed.final_field, atol=2 * 2.1e-3)
    np.testing.assert_allclose(exact.peak_per_point, fixed.peak_per_point, atol=2 * 2.1e-3)


def test_solve_then_simulate_end_to_end(files: Path) -> None:
    # solve honours the scenario's max_accel 0.5 / max_decel 0.25, prints the largest
    # acceleration used, writes a trajectory CSV of the same motion, and simulate drives it.
    sol_path = files / "solved.json"
    res = CliRunner().invoke(app, ["solve", str(files / "sc.yaml"), "-o", str(sol_path),
                                   "--trajectory-rate", "20"])
    assert res.exit_code == 0, res.output
    assert "largest acceleration used" in res.output
    doc = json.loads(sol_path.read_text())
    r = doc["robots"][0]
    assert r["max_accel"] == [0.5] * 4
    assert r["peak_accel"] <= 0.5 + 1e-12
    assert r["peak_decel"] <= 0.25 + 1e-12
    rows = np.loadtxt(files / "r1_trajectory.csv", delimiter=",", skiprows=1)
    t, v = rows[:, 0], rows[:, 4]
    # speed changes between 0.05 s samples within the limits (no jumps)
    dv = np.diff(v) / np.diff(t)
    assert dv.max() <= 0.5 + 1e-6
    assert dv.min() >= -0.25 - 1e-6
    out = files / "sim_solved.json"
    res = _run(str(files / "sc.yaml"), "--solution", str(sol_path), "--duration", "60",
               "-o", str(out))
    assert res.exit_code == 0, res.output
    t_sim, _, v_sim, a_sim = _arrays(out)
    assert a_sim.max() <= 0.5 + 1e-12
    # continuous speeds, no cell steps
    np.testing.assert_allclose(v_sim[1:], v_sim[:-1] + a_sim[:-1] * np.diff(t_sim), atol=1e-9)
