"""plot_max_field draws the simulations' own arrays; plot_slack the solution's slack."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from persimon.plotting import plot_max_field, plot_slack

from .conftest import render


def test_max_field_lines_are_the_simulated_max_field(simulations: Any) -> None:
    opt, con = simulations
    art = plot_max_field(opt, con)
    render(art.ax.figure)
    assert len(art.lines) == 2
    for line, sim in zip(art.lines, (opt, con), strict=True):
        x, y = line.get_data()
        np.testing.assert_array_equal(x, sim.times)
        np.testing.assert_array_equal(y, sim.max_field)
    assert "optimal" in art.lines[0].get_label()
    # The legend's peak is the run's exact peak_field (tracked at every event), not the
    # maximum of the samples, which it names separately when lower.
    assert f"(peak {opt.peak_field:.4g}" in art.lines[0].get_label()
    assert f"(peak {np.max(opt.max_field):.4g}" not in art.lines[0].get_label()
    assert f"samples reach {np.max(opt.max_field):.4g}" in art.lines[0].get_label()


def test_max_field_alone(simulations: Any) -> None:
    art = plot_max_field(simulations[0])
    assert len(art.lines) == 1


def test_slack_map_is_the_solution_slack_and_rings_the_binding_points(
    scenario: Any, solution: Any
) -> None:
    art = plot_slack(scenario, solution)
    render(art.ax.figure)
    # The colours are the slack, with differences from the margin below the solve's
    # verification tolerance (1e-6 relative; here far above the 1e-15 rounding) snapped to it.
    np.testing.assert_allclose(art.points.get_array(), solution.slack, rtol=0, atol=1e-6)
    assert art.binding is not None
    xy = np.asarray(scenario.points.xy)
    np.testing.assert_array_equal(art.binding.get_offsets(), xy[solution.binding])
    # Independent check of what "binding" means: those points have the smallest slack,
    # equal to the margin.
    np.testing.assert_allclose(
        solution.slack[solution.binding], solution.stability_margin, rtol=1e-6, atol=1e-9
    )
    assert f"{solution.stability_margin:.4g}" in art.ax.get_title()
    assert art.colorbar is not None
    assert art.colorbar.mappable.get_clim() == (
        pytest.approx(solution.slack.min()),
        pytest.approx(solution.slack.max()),
    )


def test_square_markers_of_close_points_do_not_hide_each_other() -> None:
    import matplotlib.pyplot as plt

    from persimon.plotting._common import (
        TILE_OVERLAP_PT,
        _points_per_metre,
        grid_marker_area,
        point_marker_areas,
    )

    fig, ax = plt.subplots()
    try:
        ax.set_xlim(-1, 5)
        ax.set_ylim(-1, 5)
        ax.set_aspect("equal")
        grid = np.array([[x, y] for x in range(5) for y in range(5)], dtype=float)
        # On a grid every point gets the tiling area, as before.
        np.testing.assert_allclose(point_marker_areas(ax, grid), grid_marker_area(ax, grid))
        # Two points 0.3 m apart among points 2 m apart (the crossing layout of the user trial):
        # their squares (side = sqrt(area) pt) are no wider than their distance (plus the
        # one-point overlap that closes pixel seams), so the one in front does not cover the
        # other; the others keep the typical size (here the largest marker, 20 pt).
        xy = np.array([[0, 0], [2, 0], [4, 0], [0, 2], [0.3, 2], [0, 4]], dtype=float)
        ppm = _points_per_metre(ax)
        side_m = np.sqrt(point_marker_areas(ax, xy)) / ppm
        assert side_m[3] <= 0.3 + TILE_OVERLAP_PT / ppm + 1e-9
        assert side_m[4] <= 0.3 + TILE_OVERLAP_PT / ppm + 1e-9
        assert TILE_OVERLAP_PT / ppm < 0.05  # the overlap hides no point: under 5 cm here
        assert side_m[0] == pytest.approx(side_m[1])
        assert side_m[0] > 0.4
    finally:
        plt.close(fig)
