"""The embedded demo scenario: what the demo promises about it, checked independently."""

from __future__ import annotations

import numpy as np
import yaml

from persimon.demo import constant_max_speed_profiles, demo_scenario, demo_scenario_text


def test_three_robots_with_heterogeneous_footprints_on_different_closed_paths() -> None:
    sc = demo_scenario()
    assert len(sc.robots) == 3
    radii = [r.footprint_radius for r in sc.robots]
    assert len(set(radii)) == 3
    kinds = [
        next(iter(set(r["path"]) - {"tolerance"}))
        for r in yaml.safe_load(demo_scenario_text())["robots"]
    ]
    assert kinds == ["rounded_rectangle", "circle", "ellipse"]
    lengths = [r.path.length for r in sc.robots]
    assert len({round(x, 6) for x in lengths}) == 3


def test_grid_of_one_to_three_thousand_points_with_hot_spots() -> None:
    sc = demo_scenario()
    n = len(sc.points.xy)
    assert 1000 <= n <= 3000
    p = np.asarray(sc.points.production)
    # base 0.03 everywhere; the largest bump (0.45 at (2, 6.5)) makes the hottest spot
    # at least 0.03 + 0.45 * exp(-0.1² / (2 * 0.9²)) > 0.47 near the grid point (2, 6.4).
    assert p.min() >= 0.03
    assert p.max() > 0.47
    hot = np.asarray(sc.points.xy)[np.argmax(p)]
    assert np.hypot(*(hot - [2.0, 6.5])) < 0.3


def test_every_point_is_covered_by_some_robot() -> None:
    sc = demo_scenario()
    xy = np.asarray(sc.points.xy)
    # Brute force, independent of the coverage arcs: distance from each point to a dense
    # sampling of each path (5 mm apart) against that robot's footprint radius.
    covered = np.zeros(len(xy), dtype=bool)
    for r in sc.robots:
        s = np.arange(0.0, r.path.length, 0.005)
        pts = r.path.point_at(s)
        from scipy.spatial import cKDTree

        d, _ = cKDTree(pts).query(xy)
        covered |= d <= r.footprint_radius - 0.005
    assert covered.all(), xy[~covered][:5]


def test_constant_max_speed_is_each_robots_upper_limit() -> None:
    sc = demo_scenario()
    for r, prof in zip(sc.robots, constant_max_speed_profiles(sc), strict=True):
        np.testing.assert_array_equal(prof.speed, r.speed.v_max)
        assert prof.length == r.path.length
