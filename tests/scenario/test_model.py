"""The frozen model: Points, Robot, Scenario invariants and the coverage cache."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from persimon.errors import ScenarioError
from persimon.scenario import (
    AvoidanceSettings,
    BasisSpec,
    Points,
    Robot,
    Scenario,
    SpeedLimits,
    scenario_from_dict,
)


def test_coverage_is_computed_once(doc: dict[str, Any]) -> None:
    sc = scenario_from_dict(doc)
    first = sc.coverage()
    assert sc.coverage() is first
    assert len(first) == 1
    # The loop is the rectangle x in [-1, 5], y in [-1, 1], footprint 1.5. Point (2, 0) is 1 m
    # from the bottom and the top edge but 3 m from the side edges: two arcs. Points (0, 0) and
    # (4, 0) are also 1 m from a side edge, so their pieces join round the corners: one arc.
    assert first[0].counts().tolist() == [1, 2, 1]


def test_points_validation() -> None:
    with pytest.raises(ScenarioError, match=r"points.production\[1\]: must be a finite rate >= 0"):
        Points([[0, 0], [1, 1]], [0.1, -1])
    with pytest.raises(ScenarioError, match="one value per point, 2"):
        Points([[0, 0], [1, 1]], [0.1])
    with pytest.raises(ScenarioError, match=r"shape \(N, 2\)"):
        Points(np.zeros((0, 2)), [])


def test_scenario_checks_names_and_lengths(doc: dict[str, Any]) -> None:
    base = scenario_from_dict(doc)
    r = base.robots[0]
    with pytest.raises(ScenarioError, match=r"robots\[1\].name: duplicate robot name 'r1'"):
        Scenario(base.points, (r, r))
    short = Robot("r2", r.path, 1.0, [1.0, 1.0], SpeedLimits.constant(r.length, 0.1, 1.0))
    with pytest.raises(ScenarioError, match=r"robots\[1\].consumption: expected one value per "):
        Scenario(base.points, (r, short))
    with pytest.raises(ScenarioError, match="at least one robot"):
        Scenario(base.points, ())


def test_value_objects() -> None:
    assert BasisSpec() == BasisSpec("rectangular", 40, 3, 1e-6)
    assert AvoidanceSettings().braking_deceleration == 1.0
    with pytest.raises(ScenarioError, match=r"basis\.kind must be"):
        BasisSpec("wavelet")  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match=r"basis\.count must be an integer >= 1"):
        BasisSpec("bspline", None)
