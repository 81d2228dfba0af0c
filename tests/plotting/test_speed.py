"""plot_speed_profile: the drawn speeds are the solution's, where they are on the path."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from persimon.errors import InputError
from persimon.motion import SpeedProfile
from persimon.plotting import plot_speed_profile, step_xy

from .conftest import render


def test_step_line_is_low_exactly_on_the_cells_the_lp_slowed_down(
    scenario: Any, solution: Any
) -> None:
    prof = solution.robots[0].profile
    art = plot_speed_profile(scenario, solution, 0)
    render(art.speed_ax.figure)
    x, y = art.speed.get_data()
    b, v = prof.breakpoints, prof.speed
    # Two vertices per cell, at the cell's ends, at the cell's speed.
    assert x.size == 2 * v.size
    np.testing.assert_allclose(x[0::2], b[:-1])
    np.testing.assert_allclose(x[1::2], b[1:])
    np.testing.assert_array_equal(y[0::2], v)
    np.testing.assert_array_equal(y[1::2], v)
    slow_drawn = np.flatnonzero(y[0::2] < 0.5 * v.max())
    slow_lp = np.flatnonzero(v < 0.5 * v.max())
    assert slow_lp.size > 0  # the LP does slow down somewhere on this scenario
    np.testing.assert_array_equal(slow_drawn, slow_lp)


def test_limits_are_drawn_as_the_scenario_speed_limits(scenario: Any, solution: Any) -> None:
    art = plot_speed_profile(scenario, solution, "right")
    _, ymin = art.v_min.get_data()
    _, ymax = art.v_max.get_data()
    assert set(ymin) == {0.05}
    assert set(ymax) == {0.8}
    lo, hi = art.speed_ax.get_ylim()
    assert lo == 0.0
    assert hi > 0.8


def test_path_is_coloured_by_the_speed_at_each_place(scenario: Any, solution: Any) -> None:
    prof = solution.robots[0].profile
    art = plot_speed_profile(scenario, solution, 0)
    assert art.path is not None
    segs = np.asarray(art.path.get_segments())
    speed = np.asarray(art.path.get_array())
    assert segs.shape[0] == speed.size
    # Independent arc length of each segment midpoint: the path is a circle of radius 0.6
    # about (1, 1) run counterclockwise from its rightmost point, so s = 0.6 * angle.
    mid = segs.mean(axis=1)
    angle = np.mod(np.arctan2(mid[:, 1] - 1.0, mid[:, 0] - 1.0), 2 * np.pi)
    s = 0.6 * angle * (prof.length / (2 * np.pi * 0.6))  # polyline length, not 2πr
    # Away from the breakpoints (the polyline/circle difference is ~1e-3 m) the colour is
    # the speed of the cell the midpoint lies in.
    far = np.min(np.abs(s[:, None] - prof.breakpoints[None, :]), axis=1) > 0.01
    assert far.sum() > 0.8 * far.size
    np.testing.assert_array_equal(speed[far], prof.speed_at(s[far]))
    # The colour scale spans the limits, so the slowest segment gets the darkest colour.
    assert art.path.get_clim() == (pytest.approx(0.05), pytest.approx(1.0))


def test_single_axes_draws_only_the_speed_panel(scenario: Any, solution: Any) -> None:
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    art = plot_speed_profile(scenario, solution, 1, ax)
    assert art.path_ax is None
    assert art.path is None
    assert art.speed_ax is ax


def test_a_profile_of_another_path_is_refused(scenario: Any) -> None:
    wrong = SpeedProfile.constant(1.0, 0.5)
    with pytest.raises(InputError, match=r"1 m long but its path is 3\.76"):
        plot_speed_profile(scenario, wrong, 0)


def test_unknown_robot_name_is_refused(scenario: Any, solution: Any) -> None:
    with pytest.raises(InputError, match="robot 'middle' is not in the scenario"):
        plot_speed_profile(scenario, solution, "middle")


def test_step_xy_hand_example() -> None:
    x, y = step_xy([0.0, 2.0, 5.0, 6.0], [1.0, 0.2, 0.7])
    assert x.tolist() == [0.0, 2.0, 2.0, 5.0, 5.0, 6.0]
    assert y.tolist() == [1.0, 1.0, 0.2, 0.2, 0.7, 0.7]


def test_drawn_speed_shows_the_ramps(scenario: Any, solution: Any) -> None:
    # The same cells with acceleration limits: the line is v_d(s), continuous, below the cell
    # speeds, with slopes d(v²)/ds / 2 = a within the limits (hand-set 0.2 m/s² here).
    import dataclasses

    from persimon.motion import DrivableProfile

    rs = solution.robots[0]
    n = rs.profile.speed.size
    limited = dataclasses.replace(rs, max_accel=np.full(n, 0.2), max_decel=np.full(n, 0.2))
    sol = dataclasses.replace(solution, robots=(limited, *solution.robots[1:]))
    art = plot_speed_profile(scenario, sol, 0)
    render(art.speed_ax.figure)
    x, y = art.speed.get_data()
    motion = DrivableProfile(rs.profile, 0.2, 0.2)
    np.testing.assert_allclose(
        y, motion.speed_at(np.minimum(x, rs.path_length * (1 - 1e-15))), atol=1e-9
    )
    assert np.max(np.abs(np.diff(y))) < 0.1  # no jumps
    assert np.all(y <= rs.profile.speed_at(np.minimum(x, rs.path_length * (1 - 1e-15))) + 1e-12)
