"""The report's third column: a synchronised plan beside the optimal and constant figures."""

from __future__ import annotations

import json
import re
from typing import Any

import pytest

from persimon.errors import InputError
from persimon.report import render_report


def _section(text: str, html_id: str) -> str:
    m = re.search(rf'<table id="{html_id}">.*?</table>', text, re.S)
    assert m is not None, html_id
    return m.group(0)


@pytest.fixture(scope="module")
def with_sync(built: Any) -> tuple[Any, Any, str]:
    from persimon.controllers import solve, with_solution_starts
    from persimon.sim import simulate

    sync = solve(built.scenario, "minmax")
    assert sync.schedule == "synchronised"
    moved = with_solution_starts(built.scenario, sync)
    sim = simulate(moved, sync, 3.0 * float(sync.period), samples=100)
    sims = {**built.simulations, "synchronised": sim}
    return sync, sim, render_report(built.scenario, built.solution, sims, synchronised=sync)


def test_solution_table_has_the_synchronised_column(with_sync: tuple[Any, Any, str]) -> None:
    sync, _, text = with_sync
    table = _section(text, "solution-table")
    assert "<th>synchronised</th>" in table
    assert f"<td>{sync.stability_margin:.4g}</td>" in table
    assert f"<td>{sync.predicted_max_field:.4g}</td>" in table
    assert f"<td>{sync.period:.4g}</td>" in table
    # Every row has the four cells (label, optimal, constant, synchronised).
    for row in re.findall(r"<tr>(.*?)</tr>", table, re.S)[1:]:
        assert row.count("<td>") == 4, row
    periods = _section(text, "periods-table")
    for r in sync.robots:
        assert f"{r.period:.4g} ({r.laps_per_period} per {sync.period:.4g} s)" in periods
    data = json.loads(re.search(r'id="persimon-data">(.*?)</script>', text, re.S).group(1))
    assert data["margin"]["synchronised"] == sync.stability_margin


def test_its_run_is_in_the_simulation_table(with_sync: tuple[Any, Any, str]) -> None:
    sync, sim, text = with_sync
    table = _section(text, "simulation-table")
    row = re.search(r"<tr><td>synchronised</td>(.*?)</tr>", table, re.S)
    assert row is not None
    assert f"<td>{sim.peak_field:.4g}</td>" in row.group(1)
    # A plan with no zone never waits: 0 stops for each robot.
    assert all(f"{r.name} 0 (0.0%)" in row.group(1) for r in sync.robots)
    # After one common period from zero the run reaches the certified periodic peak.
    assert sim.peak_field == pytest.approx(sync.predicted_max_field, rel=1e-3)


def test_without_it_the_tables_keep_three_columns(built: Any) -> None:
    text = render_report(built.scenario, built.solution, built.simulations)
    assert "synchronised" not in _section(text, "solution-table")
    assert '"synchronised": null' in text


def test_a_synchronised_plan_of_another_scenario_is_refused(built: Any,
                                                            with_sync: tuple[Any, Any, str]
                                                            ) -> None:
    import dataclasses

    sync = with_sync[0]
    other = dataclasses.replace(sync, robots=sync.robots[:1])
    with pytest.raises(InputError, match="synchronised solution has 1 robots"):
        render_report(built.scenario, built.solution, synchronised=other)
