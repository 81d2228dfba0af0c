"""plot_scenario: the points, paths, footprints and zones it draws are the scenario's."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from persimon.plotting import plot_scenario, robot_color

from .conftest import SCENARIO, build_scenario, render


def _luminance(rgba: np.ndarray) -> np.ndarray:
    # Rec. 709 relative luminance; viridis is designed to increase monotonically in it.
    return 0.2126 * rgba[:, 0] + 0.7152 * rgba[:, 1] + 0.0722 * rgba[:, 2]


def test_points_are_the_scenario_points_coloured_monotonically_in_production(scenario: Any) -> None:
    art = plot_scenario(scenario)
    render(art.ax.figure)
    xy = np.asarray(scenario.points.xy)
    p = np.asarray(scenario.points.production)
    np.testing.assert_array_equal(art.points.get_offsets(), xy)
    np.testing.assert_array_equal(art.points.get_array(), p)
    colours = art.points.get_facecolors()
    assert colours.shape == (xy.shape[0], 4)
    order = np.argsort(p, kind="stable")
    lum = _luminance(colours[order])
    assert np.all(np.diff(lum) >= -1e-12)
    # The hottest point (the bump centre (1, 1.8) is not a grid point; the nearest grid point
    # is (1, 2)) gets the brightest colour and the base-rate points the darkest.
    hottest = int(np.argmax(_luminance(colours)))
    np.testing.assert_allclose(xy[hottest], [1.0, 2.0])


def test_paths_and_footprints_match_the_robots(scenario: Any) -> None:
    art = plot_scenario(scenario, colorbar=False)
    assert art.colorbar is None
    assert len(art.paths) == len(art.footprints) == 2
    for r, robot in enumerate(scenario.robots):
        line = art.paths[r].get_xydata()
        v = np.asarray(robot.path.vertices)
        np.testing.assert_allclose(line[:-1], v)
        np.testing.assert_allclose(line[-1], v[0])  # drawn closed
        assert art.paths[r].get_label() == robot.name
        assert art.paths[r].get_color() == robot_color(r)
        # Robots start at s = 0, i.e. at centre + (radius, 0) on a circle.
        cx = SCENARIO["robots"][r]["path"]["circle"]["center"]
        np.testing.assert_allclose(art.footprints[r].center, [cx[0] + 0.6, cx[1]], atol=1e-9)
        assert art.footprints[r].get_radius() == pytest.approx(0.9)


def test_zones_are_drawn_on_each_member_path_with_their_stop_points() -> None:
    from persimon.avoidance import find_zones

    # Move the right circle over the left one: the paths now cross, so there is a zone.
    data = {**SCENARIO, "robots": [dict(SCENARIO["robots"][0]), dict(SCENARIO["robots"][1])]}
    data["robots"][1]["path"] = {
        "circle": {"center": [1.8, 1.0], "radius": 0.6},
        "tolerance": 0.002,
    }
    sc = build_scenario(data)
    zones = find_zones(sc)
    assert zones
    art = plot_scenario(sc, zones=zones)
    members = [m for z in zones for m in z.members]
    # One thick stretch per member and one stop marker per member.
    assert len(art.zones) == 2 * len(members)
    by_name = {r.name: r for r in sc.robots}
    for k, m in enumerate(members):
        stretch = art.zones[2 * k].get_xydata()
        path = by_name[m.name].path
        np.testing.assert_allclose(stretch[0], path.point_at(m.entry), atol=1e-9)
        np.testing.assert_allclose(stretch[-1], path.point_at(m.exit), atol=1e-9)
        np.testing.assert_allclose(
            art.zones[2 * k + 1].get_xydata()[0], path.point_at(m.stop), atol=1e-9
        )


def test_draws_into_given_axes_and_returns_it(scenario: Any) -> None:
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    art = plot_scenario(scenario, ax)
    assert art.ax is ax
