"""Speed limits: overrides, wrap-around, the lateral-acceleration limit, cell bounds."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from persimon.errors import ScenarioError
from persimon.scenario import SpeedLimits, scenario_from_dict


def _limits(doc: dict[str, Any], speed: dict[str, Any], path: Any = None) -> SpeedLimits:
    doc["robots"][0]["speed"] = speed
    if path is not None:
        doc["robots"][0]["path"] = path
    return scenario_from_dict(doc).robots[0].speed


def test_constant_limits(doc: dict[str, Any]) -> None:
    lim = _limits(doc, {"min": 0.2, "max": 0.7})
    assert lim.breakpoints.tolist() == [0.0, 16.0]
    assert lim.is_constant
    assert lim.at([0.0, 15.9, 31.0])[1].tolist() == [0.7, 0.7, 0.7]


def test_override_replaces_on_its_stretch(doc: dict[str, Any]) -> None:
    lim = _limits(
        doc,
        {
            "min": 0.1,
            "max": 1.0,
            "overrides": [
                {"from": 2.0, "to": 5.0, "max": 0.5},
                {"from": 4.0, "to": 6.0, "min": 0.3},
            ],
        },
    )
    # Later overrides win where they overlap: [4, 5) has max 0.5 (first) and min 0.3 (second).
    assert lim.breakpoints.tolist() == [0.0, 2.0, 4.0, 5.0, 6.0, 16.0]
    assert lim.v_min.tolist() == [0.1, 0.1, 0.3, 0.3, 0.1]
    assert lim.v_max.tolist() == [1.0, 0.5, 0.5, 1.0, 1.0]


def test_override_wraps_across_zero(doc: dict[str, Any]) -> None:
    lim = _limits(
        doc, {"min": 0.1, "max": 1.0, "overrides": [{"from": 14.0, "to": 1.0, "max": 0.4}]}
    )
    # [14, 16) ∪ [0, 1) is slow.
    assert lim.breakpoints.tolist() == [0.0, 1.0, 14.0, 16.0]
    assert lim.v_max.tolist() == [0.4, 1.0, 0.4]
    _, vmax = lim.at([15.0, 0.5, 7.0, 16.5])
    assert vmax.tolist() == [0.4, 0.4, 1.0, 0.4]


def test_later_override_can_raise_the_maximum(doc: dict[str, Any]) -> None:
    lim = _limits(
        doc,
        {
            "min": 0.1,
            "max": 1.0,
            "overrides": [
                {"from": 0.0, "to": 16.0, "max": 0.5},
                {"from": 3.0, "to": 4.0, "max": 2.0},
            ],
        },
    )
    assert lim.v_max.tolist() == [0.5, 2.0, 0.5]


@pytest.mark.parametrize("radius", [0.5, 2.0, 4.0])
@pytest.mark.parametrize("a_max", [0.3, 1.0])
def test_lateral_acceleration_on_a_circle(doc: dict[str, Any], radius: float, a_max: float) -> None:
    # Uniform circular motion: lateral acceleration v² / R, so a_max caps v at sqrt(a_max R).
    doc["points"]["xy"] = [[0.0, 0.0]]
    lim = _limits(
        doc,
        {"min": 0.01, "max": 10.0, "lateral_acceleration": a_max},
        {"circle": {"center": [0, 0], "radius": radius}},
    )
    np.testing.assert_allclose(lim.v_max, math.sqrt(a_max * radius), rtol=1e-9)
    np.testing.assert_allclose(lim.v_min, 0.01)


def test_lateral_acceleration_does_not_raise_the_maximum(doc: dict[str, Any]) -> None:
    doc["points"]["xy"] = [[0.0, 0.0]]
    # sqrt(1.0 * 4) = 2 m/s > max 0.5: the base maximum holds.
    lim = _limits(
        doc,
        {"min": 0.1, "max": 0.5, "lateral_acceleration": 1.0},
        {"circle": {"center": [0, 0], "radius": 4.0}},
    )
    assert lim.v_max.tolist() == [0.5]


def test_lateral_acceleration_on_a_rounded_rectangle(doc: dict[str, Any]) -> None:
    doc["points"]["xy"] = [[0.0, 0.0]]
    # Straight sides (κ = 0) keep max 3; corner arcs of radius 1 cap v at sqrt(1 * 1) = 1, and
    # segments touching a corner vertex take the larger curvature of their two ends.
    lim = _limits(
        doc,
        {"min": 0.1, "max": 3.0, "lateral_acceleration": 1.0},
        {"rounded_rectangle": {"center": [0, 0], "width": 6, "height": 4, "corner_radius": 1.0}},
    )
    assert lim.v_max.max() == 3.0
    assert lim.v_max.min() == pytest.approx(1.0, rel=1e-9)
    s = np.linspace(0, lim.length, 2001)[:-1]
    _, vmax = lim.at(s)
    slow = np.diff(np.r_[vmax == 3.0, vmax[0] == 3.0].astype(int))
    # Four corners: four separate slow stretches.
    assert np.count_nonzero(slow == -1) == 4


def test_lateral_limit_below_minimum_is_an_error(doc: dict[str, Any]) -> None:
    doc["points"]["xy"] = [[0.0, 0.0]]
    # sqrt(0.5 * 2) = 1 m/s < min 1.5 m/s.
    with pytest.raises(ScenarioError) as info:
        _limits(
            doc,
            {"min": 1.5, "max": 3.0, "lateral_acceleration": 0.5},
            {"circle": {"center": [0, 0], "radius": 2.0}},
        )
    text = str(info.value)
    assert text.startswith(
        "robots[0].speed.lateral_acceleration: the limit sqrt(a_max / curvature) = 1 m/s on [0, "
    )
    assert "below the minimum speed 1.5 m/s (got lateral_acceleration 0.5 m/s²)" in text


def test_speed_limits_validation() -> None:
    with pytest.raises(ScenarioError, match=r"must satisfy 0 <= v_min <= v_max, v_max > 0"):
        SpeedLimits([0.0, 1.0], [2.0], [1.0])
    with pytest.raises(ScenarioError, match=r"got v_min -0.1, v_max 1 m/s"):
        SpeedLimits([0.0, 1.0], [-0.1], [1.0])
    with pytest.raises(ScenarioError, match=r"got v_min 0, v_max 0 m/s"):
        SpeedLimits([0.0, 1.0], [0.0], [0.0])
    # a zero minimum speed is a valid limit (the margin objective refuses it at solve time)
    assert SpeedLimits([0.0, 1.0], [0.0], [1.0]).v_min.tolist() == [0.0]
    with pytest.raises(ScenarioError, match="must start at 0 and increase strictly"):
        SpeedLimits([0.0, 1.0, 1.0], [1.0, 1.0], [1.0, 1.0])
    lim = SpeedLimits([0.0, 1.0, 2.0, 3.0], [0.1, 0.1, 0.2], [1.0, 1.0, 1.0])
    assert lim.breakpoints.tolist() == [0.0, 2.0, 3.0]  # equal neighbours merged
    assert not lim.breakpoints.flags.writeable


def _brute_force_bounds(lim: SpeedLimits, b: np.ndarray) -> tuple[list[float], list[float]]:
    """Double loop over cells and pieces: max v_min / min v_max over overlaps > 1e-9 m."""
    lo_out, hi_out = [], []
    B = lim.breakpoints.tolist()
    for j in range(len(b) - 1):
        lo, hi = -math.inf, math.inf
        for k in range(len(B) - 1):
            overlap = min(b[j + 1], B[k + 1]) - max(b[j], B[k])
            if overlap > 1e-9:
                lo = max(lo, float(lim.v_min[k]))
                hi = min(hi, float(lim.v_max[k]))
        if lo == -math.inf:  # a sliver cell (shorter than atol): the piece at its midpoint
            mid = 0.5 * (b[j] + b[j + 1])
            k = next(k for k in range(len(B) - 1) if B[k] <= mid < B[k + 1])
            lo, hi = float(lim.v_min[k]), float(lim.v_max[k])
        lo_out.append(lo)
        hi_out.append(hi)
    return lo_out, hi_out


@st.composite
def _limits_and_cells(draw: st.DrawFn) -> tuple[SpeedLimits, np.ndarray]:
    L = draw(st.floats(1.0, 50.0))
    k = draw(st.integers(1, 8))
    cuts = draw(st.lists(st.floats(0.01, 0.99), min_size=k - 1, max_size=k - 1, unique=True))
    # Distinct fractions can still round to the same arc length once scaled by L.
    B = np.unique(np.array([0.0, *(c * L for c in cuts), L]))
    k = B.size - 1
    vmin = np.array(draw(st.lists(st.floats(0.05, 1.0), min_size=k, max_size=k)))
    extra = np.array(draw(st.lists(st.floats(0.0, 2.0), min_size=k, max_size=k)))
    lim = SpeedLimits(B, vmin, vmin + extra)
    j = draw(st.integers(1, 12))
    inner = draw(st.lists(st.floats(0.001, 0.999), min_size=j - 1, max_size=j - 1, unique=True))
    # Some cells share breakpoints with the limits, to exercise the boundaries.
    shared = draw(st.lists(st.sampled_from(B[1:-1].tolist() or [L / 2]), max_size=3))
    b = np.unique(np.array([0.0, *(c * L for c in inner), *shared, L]))
    return lim, b


@given(_limits_and_cells())
@settings(max_examples=150, deadline=None)
def test_cell_bounds_match_brute_force(case: tuple[SpeedLimits, np.ndarray]) -> None:
    lim, b = case
    vmin, vmax = lim.cell_bounds(b)
    want_lo, want_hi = _brute_force_bounds(lim, b)
    np.testing.assert_allclose(vmin, want_lo)
    np.testing.assert_allclose(vmax, want_hi)


def test_cell_bounds_hand_example() -> None:
    lim = SpeedLimits([0.0, 2.0, 5.0, 10.0], [0.1, 0.3, 0.2], [1.0, 0.5, 0.8])
    vmin, vmax = lim.cell_bounds([0.0, 2.0, 4.0, 6.0, 10.0])
    # [0,2) lies in piece 0; [2,4) in piece 1; [4,6) meets pieces 1 and 2; [6,10) piece 2.
    assert vmin.tolist() == [0.1, 0.3, 0.3, 0.2]
    assert vmax.tolist() == [1.0, 0.5, 0.5, 0.8]


def test_cell_bounds_ignore_rounding_slivers() -> None:
    lim = SpeedLimits([0.0, 2.0, 4.0], [0.1, 0.3], [1.0, 0.5])
    # A cell boundary 1e-13 m before the limit breakpoint does not pick up piece 1.
    vmin, vmax = lim.cell_bounds([0.0, 2.0 - 1e-13, 4.0])
    assert vmin.tolist() == [0.1, 0.3]
    assert vmax.tolist() == [1.0, 0.5]


def test_cell_bounds_reject_bad_breakpoints() -> None:
    lim = SpeedLimits.constant(4.0, 0.1, 1.0)
    with pytest.raises(ScenarioError, match="cell breakpoints must increase strictly"):
        lim.cell_bounds([0.0, 3.0, 2.0, 4.0])
    with pytest.raises(ScenarioError, match=r"within \[0, 4\] m"):
        lim.cell_bounds([0.0, 5.0])
