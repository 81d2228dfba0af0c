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
