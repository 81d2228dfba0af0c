"""``run_demo(synchronised=True)``: the third column is a certified, conflict-free plan."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from persimon.demo import run_demo


@pytest.mark.slow
def test_synchronised_column_is_conflict_free_with_its_certified_peak(tmp_path: Path) -> None:
    res = run_demo(tmp_path, quick=True, progress=False, laps=3.0, synchronised=True,
                   synchronised_time_limit=5.0)
    sync, sim = res.synchronised, res.sim_synchronised
    assert sync is not None
    assert sim is not None
    assert sync.schedule == "synchronised"
    # Never stopped by the supervisor, and the field from zero reaches exactly the certified
    # periodic peak once a full period has passed (3 slowest optimal laps >> 2 common periods).
    assert sum(len(w) for w in res.stops_synchronised.values()) == 0
    assert sim.duration >= 2 * sync.period
    assert sim.peak_field == pytest.approx(sync.predicted_max_field, rel=1e-3)
    rows = res.summary_rows()
    assert all(len(r) == 4 for r in rows)
    assert rows[1][3] == f"{sim.peak_field:.4g}"
    assert (tmp_path / "solution_synchronised.json").is_file()
    assert np.isfinite(float(rows[0][3]))
    # At least a quarter of the optimal margin is kept (run_demo's synchronised_margin_share).
    assert sync.stability_margin >= 0.25 * res.solution.stability_margin * (1 - 1e-6)
    # The report has the third column with the plan's certified peak, and its run's row.
    html = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "<th>synchronised</th>" in html
    assert f"<td>{sync.predicted_max_field:.4g}</td>" in html
    assert "<tr><td>synchronised</td>" in html


def test_with_acceleration_limits_the_column_is_drivable(tmp_path: Path) -> None:
    # Engineer R's demo: max_accel = max_decel = 0.5 m/s² on every robot. The column's plan
    # carries the limits, its supervised run (ramps driven) never stops, and the exact
    # simulation of that run reaches the certified peak.
    from persimon.demo._pipeline import _synchronised_column, demo_scenario
    from persimon.scenario import scenario_from_dict, scenario_to_dict

    doc = scenario_to_dict(demo_scenario())
    for r in doc["robots"]:
        r["speed"] |= {"max_accel": 0.5, "max_decel": 0.5}
    sc = scenario_from_dict(doc)
    from persimon.avoidance import find_zones

    files: dict[str, Path] = {}
    sync, sim, stops, note = _synchronised_column(sc, find_zones(sc), 200.0, 30.0, 0.0,
                                                  tmp_path, files)
    assert note == ""
    assert sync is not None
    assert all(r.limited for r in sync.robots)
    assert sum(len(w) for w in stops.values()) == 0
    assert sim.duration >= 2 * sync.period
    assert sim.peak_field == pytest.approx(sync.predicted_max_field, rel=1e-3)


def test_without_a_certified_plan_the_column_says_why(tmp_path: Path) -> None:
    # A margin floor above the best margin (0.0988, the margin LP's optimum): no plan.
    from persimon.demo._pipeline import _synchronised_column, demo_scenario

    files: dict[str, Path] = {}
    sync, sim, stops, note = _synchronised_column(demo_scenario(), (), 10.0, 5.0, 0.2,
                                                  tmp_path, files)
    assert sync is None
    assert sim is None
    assert stops == {}
    assert note.startswith("synchronised: not available (no synchronised plan keeps")
    assert files == {}
