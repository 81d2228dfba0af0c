"""``solve --schedule synchronised`` then ``simulate --avoid-collisions`` of the written plan."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from avoidance.layouts import two_loops
from persimon.cli import app
from persimon.scenario import dump_scenario


def test_written_plan_runs_without_a_stop_and_with_the_certified_peak(tmp_path: Path) -> None:
    scen = dump_scenario(two_loops(), tmp_path / "two.yaml")
    sol_path = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(scen), "-o", str(sol_path), "--objective",
                                   "minmax", "--schedule", "synchronised"])
    assert res.exit_code == 0, res.output
    assert "synchronised: common period" in res.output
    sol = json.loads(sol_path.read_text())
    T = sol["period"]
    sim_path = tmp_path / "sim.json"
    # Three periods from zero: one to reach the periodic state, then at least one full period.
    res = CliRunner().invoke(app, ["simulate", str(scen), "--solution", str(sol_path), "-o",
                                   str(sim_path), "--duration", str(3 * T),
                                   "--avoid-collisions"])
    assert res.exit_code == 0, res.output
    sim = json.loads(sim_path.read_text())
    for r in sim["robots"]:
        assert r["stops"] == []
        # Started where the plan says (the solution's start, not the scenario's).
        start = next(q["start"] for q in sol["robots"] if q["name"] == r["name"])
        assert r["trajectory"]["s"][0] == pytest.approx(start)
    assert sim["peak_field"] == pytest.approx(sol["predicted_max_field"], rel=1e-3)


def test_independent_minmax_and_avoid_collisions_refusals(tmp_path: Path) -> None:
    scen = dump_scenario(two_loops(), tmp_path / "two.yaml")
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(scen), "-o", str(out), "--schedule",
                                   "synchronised", "--avoid-collisions"])
    assert res.exit_code == 2
    assert "conflict-free by construction" in res.output
    res = CliRunner().invoke(app, ["solve", str(scen), "-o", str(out), "--schedule", "sometimes"])
    assert res.exit_code == 2
    assert "--schedule must be one of independent, synchronised (got 'sometimes')" in res.output
    assert not out.exists()
