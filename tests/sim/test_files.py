"""Simulation files round-trip through JSON and npz."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from persimon.errors import SolutionFileError
from persimon.motion import SpeedProfile, Trajectory
from persimon.sim import load_simulation, simulate_arrays, write_simulation

from ._cases import arcs


def _result():  # type: ignore[no-untyped-def]
    a = arcs(10.0, [[(2.0, 3.0)], [(9.0, 11.0)]])
    tr = Trajectory.from_profile(SpeedProfile([0, 4, 10], [1.0, 2.0]), 1.0, 50.0)
    return simulate_arrays([a], [[20.0, 5.0]], [1.0, 0.5], [tr], 50.0, names=["r1"],
                           snapshot_times=[10.0, 20.0])


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_round_trip(tmp_path: Path, suffix: str) -> None:
    r = _result()
    path = write_simulation(tmp_path / f"sim{suffix}", r,
                            robot_extra={"r1": {"stops": [], "min_distance": {}}})
    back = load_simulation(path)
    assert back.peak_field == r.peak_field
    for name in ("final_field", "peak_per_point", "times", "max_field", "snapshots"):
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    assert back.robot_names == ("r1",)
    np.testing.assert_array_equal(back.trajectories[0].s, r.trajectories[0].s)
    assert back.n_coverage_events == r.n_coverage_events


def test_json_has_the_documented_keys(tmp_path: Path) -> None:
    write_simulation(tmp_path / "s.json", _result())
    doc = json.loads((tmp_path / "s.json").read_text())
    for key in ("duration", "peak_field", "final_field", "peak_per_point", "times",
                "max_field", "robots"):
        assert key in doc
    assert set(doc["robots"][0]["trajectory"]) >= {"t", "s"}


def test_bad_file(tmp_path: Path) -> None:
    (tmp_path / "x.json").write_text('{"robots": [{"name": "a"}]}')
    with pytest.raises(SolutionFileError, match=r"robots\[0\].trajectory"):
        load_simulation(tmp_path / "x.json")
    with pytest.raises(SolutionFileError, match="does not exist"):
        load_simulation(tmp_path / "missing.json")
