"""The ``field`` block: linear (default) or Kalman variance, validated per field."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from persimon.errors import ScenarioError
from persimon.scenario import dump_scenario, load_scenario, scenario_from_dict

BASE = {
    "points": {"xy": [[0.0, 0.0], [1.0, 0.0]], "production": 0.1},
    "robots": [{"name": "r", "path": {"waypoints": [[-1, -0.5], [2, -0.5], [2, 0.5], [-1, 0.5]]},
                "footprint": {"radius": 0.8}, "consumption": 2.0,
                "speed": {"min": 0.1, "max": 1.0}}],
}


def _with(field: dict) -> dict:
    doc = copy.deepcopy(BASE)
    doc["field"] = field
    return doc


def test_default_is_linear() -> None:
    assert not scenario_from_dict(BASE).field_model.is_kalman


def test_kalman_scalar_and_per_point() -> None:
    sc = scenario_from_dict(_with({"model": "kalman", "process_noise": [0.5, 1.0],
                                   "measurement_noise": 2.0}))
    np.testing.assert_array_equal(sc.field_model.process_noise, [0.5, 1.0])
    np.testing.assert_array_equal(sc.field_model.measurement_noise, [2.0, 2.0])


@pytest.mark.parametrize(
    ("field", "match"),
    [
        ({"model": "kalman", "measurement_noise": 1.0}, r"field\.process_noise is required"),
        ({"model": "kalman", "process_noise": 1.0, "measurement_noise": 0.0},
         r"field\.measurement_noise"),
        ({"model": "kalman", "process_noise": -1.0, "measurement_noise": 1.0},
         r"field\.process_noise"),
        ({"model": "kalman", "process_noise": [1.0], "measurement_noise": 1.0},
         r"field\.process_noise: expected a number or one value per point, 2 \(got 1\)"),
        ({"model": "linear", "process_noise": 1.0}, r"apply to field\.model: kalman only"),
        ({"model": "gaussian"}, r"field\.model"),
    ],
)
def test_bad_field_blocks(field: dict, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        scenario_from_dict(_with(field))


@pytest.mark.parametrize("suffix", [".yaml", ".json", ".toml"])
def test_round_trip(tmp_path, suffix: str) -> None:
    sc = scenario_from_dict(_with({"model": "kalman", "process_noise": [0.5, 1.0],
                                   "measurement_noise": [2.0, 3.0]}))
    back = load_scenario(dump_scenario(sc, tmp_path / f"s{suffix}"))
    np.testing.assert_array_equal(back.field_model.process_noise, [0.5, 1.0])
    np.testing.assert_array_equal(back.field_model.measurement_noise, [2.0, 3.0])


def test_process_noise_as_bumps() -> None:
    sc = scenario_from_dict(_with({"model": "kalman", "measurement_noise": 1.0, "process_noise": {
        "base": 0.1, "bumps": [{"center": [0.0, 0.0], "sigma": 1.0, "amplitude": 2.0}]}}))
    # base + 2 exp(-d²/2): d = 0 → 2.1, d = 1 → 0.1 + 2 e^{-1/2}
    np.testing.assert_allclose(sc.field_model.process_noise, [2.1, 0.1 + 2 * np.exp(-0.5)])
