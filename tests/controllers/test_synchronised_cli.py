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


def test_acceleration_limits_where_no_constant_speeds_stabilise_exit_3(tmp_path: Path) -> None:
    # Two circles of radius 2 m (L = 4π = 12.57 m); each point lies on one circle and is
    # covered over about two footprint radii, 1.2 m, so at ANY constant speed for about
    # 1.2/12.57 = 9.5 % of the time, removing c · 0.095 = 0.19 < p = 0.5 per second:
    # unbounded. (Slowing to v_min = 0.2 over it covers 6/(6 + 11.4) = 34 % of the time,
    # 0.69 > 0.5, so cell speeds could, but only by braking hard: the drivable version of
    # the cell plan loses it.) Where neither works the refusal says both, exit 3.
    from persimon.scenario import scenario_from_dict, scenario_to_dict

    doc = scenario_to_dict(two_loops())
    for r in doc["robots"]:
        r["speed"] |= {"max_accel": 0.5, "max_decel": 0.5}
    doc["points"]["production"] = 0.5
    scen = dump_scenario(scenario_from_dict(doc), tmp_path / "acc.yaml")
    out = tmp_path / "sol.json"
    res = CliRunner().invoke(app, ["solve", str(scen), "-o", str(out), "--objective", "minmax"])
    assert res.exit_code == 3, res.output
    assert "could not be driven conflict-free" in res.output
    assert "at one constant speed per robot" in res.output
    assert "use --objective margin" in res.output
    assert not out.exists()


def test_report_takes_the_synchronised_plan_as_a_third_column(tmp_path: Path) -> None:
    scen = dump_scenario(two_loops(), tmp_path / "two.yaml")
    indep, sync = tmp_path / "indep.json", tmp_path / "sync.json"
    runner = CliRunner()
    for out, extra in ((indep, []), (sync, ["--objective", "minmax"])):
        res = runner.invoke(app, ["solve", str(scen), "-o", str(out), *extra])
        assert res.exit_code == 0, res.output
    html = tmp_path / "r.html"
    res = runner.invoke(app, ["report", str(scen), "--solution", str(indep), "--synchronised",
                              str(sync), "-o", str(html), "--no-progress"])
    assert res.exit_code == 0, res.output
    text = html.read_text(encoding="utf-8")
    peak = json.loads(sync.read_text())["predicted_max_field"]
    assert "<th>synchronised</th>" in text
    assert f"<td>{peak:.4g}</td>" in text
    # An independent plan is not a synchronised one: exit 2, nothing written.
    html2 = tmp_path / "r2.html"
    res = runner.invoke(app, ["report", str(scen), "--solution", str(indep), "--synchronised",
                              str(indep), "-o", str(html2), "--no-progress"])
    assert res.exit_code == 2
    assert "expected a synchronised solution file" in res.output
    assert not html2.exists()
