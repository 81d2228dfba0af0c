"""plot_field_surface and plot_field_snapshot draw the given field at the given positions."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from persimon.errors import InputError
from persimon.plotting import (
    CIRCLE_MAX_AREA,
    field_marker_area,
    plot_field_snapshot,
    plot_field_surface,
)

from .conftest import render


def test_marker_area_is_proportional_to_the_field() -> None:
    # reference 4 gets CIRCLE_MAX_AREA; 1 gets a quarter of it; negatives clip to 0.
    a = field_marker_area([4.0, 1.0, 0.0, -1.0], reference=4.0)
    np.testing.assert_allclose(a, [CIRCLE_MAX_AREA, CIRCLE_MAX_AREA / 4, 0.0, 0.0])


def test_snapshot_circle_sizes_are_proportional_to_the_simulated_field(
    scenario: Any, simulations: Any
) -> None:
    opt, _ = simulations
    k = 6
    field = np.asarray(opt.snapshots[k])
    art = plot_field_snapshot(scenario, field, time=float(opt.snapshot_times[k]))
    render(art.ax.figure)
    sizes = art.points.get_sizes()
    assert sizes.size == field.size
    positive = field > 0
    assert positive.sum() > 10
    # Area / field is one constant, and the largest field gets the largest circle.
    ratio = sizes[positive] / field[positive]
    assert art.max_area == CIRCLE_MAX_AREA  # a coarse grid: the default cap
    np.testing.assert_allclose(ratio, CIRCLE_MAX_AREA / field.max(), rtol=1e-12)
    np.testing.assert_array_equal(sizes[~positive], 0.0)
    assert art.time.get_text() == f"t = {opt.snapshot_times[k]:.1f} s"


def test_snapshot_draws_footprints_at_positions_and_marks_waiting_robots(scenario: Any) -> None:
    field = np.ones(len(scenario.points.xy))
    pos = np.array([[1.0, 1.6], [3.6, 1.0]])
    art = plot_field_snapshot(scenario, field, pos, waiting=[False, True], reference=2.0)
    for r in range(2):
        np.testing.assert_allclose(art.footprints[r].center, pos[r])
        assert art.footprints[r].get_radius() == pytest.approx(0.9)
    # Moving robot: translucent fill; waiting robot: hollow, dashed and labelled.
    assert art.footprints[0].get_facecolor()[3] == pytest.approx(0.45)
    assert art.footprints[1].get_facecolor()[3] == 0.0
    assert art.footprints[1].get_linestyle() == "--"
    assert art.labels[0].get_text() == "left"
    assert art.labels[1].get_text() == "right waiting"
    # A fixed reference: field 1 with reference 2 is half the largest area.
    np.testing.assert_allclose(art.points.get_sizes(), CIRCLE_MAX_AREA / 2)
    # update() moves the robots and clears the waiting state.
    art.update(2 * field, pos[::-1], 5.0, [False, False])
    np.testing.assert_allclose(art.footprints[0].center, pos[1])
    assert art.labels[1].get_text() == "right"
    np.testing.assert_allclose(art.points.get_sizes(), CIRCLE_MAX_AREA)


def test_surface_heights_are_the_field_and_robots_sit_at_their_positions(scenario: Any) -> None:
    xy = np.asarray(scenario.points.xy)
    field = xy[:, 0]  # z = x: a plane rising from 0 to 4 along x
    pos = np.array([[1.6, 1.0], [2.4, 1.0]])
    art = plot_field_surface(scenario, field, pos)
    render(art.ax.figure)
    # plot_trisurf colours each triangle by its mean height: for z = x on a 0.5 m grid the
    # means lie in (0, 4) and reach within one grid cell of both ends.
    faces = np.asarray(art.surface.get_array())
    assert 0.0 < faces.min() < 0.5
    assert 3.5 < faces.max() < 4.0
    for r in range(2):
        xs, ys, zs = art.robots[r].get_data_3d()
        np.testing.assert_allclose([xs[0], ys[0]], pos[r])
        # On the plane z = x (plus a lift of 1 % of the top so it is not hidden).
        assert zs[0] == pytest.approx(pos[r, 0] + 0.04, abs=1e-9)
    assert art.ax.get_zlim()[1] == pytest.approx(4.2)


def test_field_of_the_wrong_size_is_refused(scenario: Any) -> None:
    with pytest.raises(InputError, match=r"field must have one value per point, shape \(45,\)"):
        plot_field_snapshot(scenario, np.ones(3))
    with pytest.raises(InputError, match=r"positions must be one \(x, y\) per robot"):
        plot_field_surface(scenario, np.ones(45), np.zeros((3, 2)))


def test_dense_grids_get_smaller_circles_still_proportional_to_the_field() -> None:
    from matplotlib.figure import Figure

    from persimon.demo import demo_scenario

    sc = demo_scenario()  # about 2 000 points, 0.2 m apart
    field = np.asarray(sc.points.production)
    # One panel of a three-panel figure, as in the demo's snapshots figure.
    ax = Figure(figsize=(15.0, 4.8), layout="constrained").subplots(1, 3)[0]
    art = plot_field_snapshot(sc, field, ax=ax)
    assert art.max_area < CIRCLE_MAX_AREA
    np.testing.assert_allclose(
        art.points.get_sizes() / field, art.max_area / field.max(), rtol=1e-12
    )
