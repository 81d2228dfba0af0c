"""The speed block's acceleration limits: max_accel / max_decel, base and per stretch."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest

from persimon.errors import ScenarioError
from persimon.scenario import scenario_from_dict, scenario_to_dict

from ._helpers import MINIMAL


def _doc(**speed: Any) -> dict[str, Any]:
    doc = copy.deepcopy(MINIMAL)
    doc["robots"][0]["speed"].update(speed)
    return doc


def test_no_limits_by_default() -> None:
    lim = scenario_from_dict(_doc()).robots[0].speed
    assert not lim.accel_limited
    assert np.all(np.isinf(lim.max_accel))


def test_base_and_stretch_limits() -> None:
    L = scenario_from_dict(_doc()).robots[0].length
    doc = _doc(
        max_accel=0.5,
        max_decel=0.8,
        overrides=[{"from": 0.25 * L, "to": 0.5 * L, "max_decel": 0.2}],
    )
    lim = scenario_from_dict(doc).robots[0].speed
    assert lim.accel_limited
    np.testing.assert_allclose(lim.breakpoints, [0.0, 0.25 * L, 0.5 * L, L])
    np.testing.assert_array_equal(lim.max_accel, [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(lim.max_decel, [0.8, 0.2, 0.8])
    # a cell straddling the slow-braking stretch takes its stricter limit
    acc, dec = lim.cell_accel_bounds([0.0, 0.3 * L, L])
    np.testing.assert_array_equal(dec, [0.2, 0.2])
    np.testing.assert_array_equal(acc, [0.5, 0.5])
    # the dump writes them back and reads as the same limits
    back = scenario_from_dict(scenario_to_dict(scenario_from_dict(doc))).robots[0].speed
    np.testing.assert_array_equal(back.max_decel, lim.max_decel)
    np.testing.assert_array_equal(back.breakpoints, lim.breakpoints)


@pytest.mark.parametrize(
    ("speed", "message"),
    [
        ({"max_accel": 0}, r"^robots\[0\]\.speed\.max_accel: must be > 0 m/s² \(got 0\)$"),
        ({"max_decel": -1.0}, r"^robots\[0\]\.speed\.max_decel: must be > 0 m/s² \(got -1.0\)$"),
        (
            {"overrides": [{"from": 0.0, "to": 1.0, "max_accel": 0.0}]},
            r"^robots\[0\]\.speed\.overrides\[0\]\.max_accel: must be > 0 m/s²",
        ),
        ({"max_accel": "fast"}, r"^robots\[0\]\.speed\.max_accel: "),
    ],
)
def test_bad_limits_name_the_field(speed: dict[str, Any], message: str) -> None:
    with pytest.raises(ScenarioError, match=message) as info:
        scenario_from_dict(_doc(**speed))
    assert "\n" not in str(info.value)
