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


@pytest.mark.parametrize(("spacing", "width"), [(0.5, 4.4), (0.5, 5.0), (0.5, 5.6), (0.5, 6.0),
                                               (0.5, 6.4), (0.5, 7.2), (1.0, 6.4), (1.5, 5.0),
                                               (2.0, 6.4)])
def test_a_grid_map_tiles_or_shows_plain_gaps_never_hairline_seams(spacing: float,
                                                                   width: float) -> None:
    # Square markers are snapped to whole pixels. A user's 13 x 9 grid at the default size
    # (spacing just above the largest square) drew squares a hair narrower than the spacing:
    # one-pixel white lines across the map, boundaries that are not in the data. Now squares
    # either tile (no background pixel between the outermost centres) or, for sparser
    # points, leave gaps of a fifth of the spacing (several pixels), never hairlines.
    import matplotlib.pyplot as plt

    from persimon.plotting._common import (
        MAX_SIDE_PT,
        SPARSE_FILL,
        TILE_OVERLAP_PT,
        _points_per_metre,
    )

    data = {**SCENARIO, "points": {"grid": {"rectangle": [-3.0, -2.0, 3.0, 2.0],
                                            "spacing": spacing}, "production": 0.02}}
    data["robots"] = [{**SCENARIO["robots"][0], "path": {"circle": {"center": [0.0, 0.0],
                                                                    "radius": 2.6}}}]
    sc = build_scenario(data)
    fig, ax = plt.subplots(figsize=(width, 0.75 * width), layout="constrained")
    try:
        art = plot_scenario(sc, ax)
        art.points.set_array(np.zeros(sc.n_points))  # one colour: any gap is white on it
        for artist in [*ax.lines, *ax.patches]:  # paths, footprints, start dots
            artist.set_visible(False)
        spacing_pt = spacing * _points_per_metre(ax)
        side_pt = float(np.sqrt(art.points.get_sizes()[0]))
        # The squares were sized for this layout: as wide as the spacing (plus the overlap),
        # or a fraction of it.
        assert side_pt == pytest.approx(spacing_pt + TILE_OVERLAP_PT if spacing_pt <= MAX_SIDE_PT
                                        else min(MAX_SIDE_PT, SPARSE_FILL * spacing_pt))
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
        xy = np.asarray(sc.points.xy)
        (x0, y0), (x1, y1) = ax.transData.transform([xy.min(axis=0), xy.max(axis=0)])
        h = img.shape[0]
        top = int(h - y1) + 2
        box = img[top : int(h - y0) - 2, int(x0) + 2 : int(x1) - 2]
        # The pixel row through the middle row of square centres.
        ys = np.unique(xy[:, 1])
        mid = int(h - ax.transData.transform([[0.0, ys[ys.size // 2]]])[0, 1]) - top
        white = box.min(axis=2) >= 250
        assert box.size
        if spacing_pt <= MAX_SIDE_PT:
            assert not white.any(), f"{int(white.sum())} white pixels inside a tiled map"
        else:
            row = white[mid]
            edges = np.flatnonzero(np.diff(np.concatenate(([0], row.astype(int), [0]))))
            runs = edges[1::2] - edges[::2]
            px_per_pt = fig.dpi / 72.0
            gap_px = (1.0 - SPARSE_FILL) * spacing_pt * px_per_pt
            assert runs.size, "no gap between sparse squares"
            assert runs.min() >= gap_px - 2, (runs.tolist(), gap_px)
    finally:
        plt.close(fig)
