"""Collision zones: hand-derived geometry, a brute-force oracle, merging, JSON."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from persimon.avoidance import (
    Zone,
    ZoneMember,
    braking_distance,
    find_zones,
    find_zones_on_paths,
    zones_from_json,
    zones_to_json,
)
from persimon.errors import InputError, ScenarioError, SolutionFileError
from persimon.geometry import ClosedPath

from .layouts import eight_and_circle, figure_eight_waypoints, three_loops, two_loops

D = 0.5  # clearance used by the hand-derived cases: bodies 0.2 + 0.2, safety 0.1
BRAKE = 0.6  # braking distance 1²/(2·1) + 1·0.1


def zones_of(paths: list[ClosedPath], brake: float = BRAKE) -> tuple[Zone, ...]:
    names = [f"r{i}" for i in range(len(paths))]
    return find_zones_on_paths(names, paths, [0.2] * len(paths), 0.1, [brake] * len(paths))


def oblique_pair(theta: float) -> tuple[ClosedPath, ClosedPath]:
    """A's top edge runs along y = 0 (s = 10 at the origin); B's first edge crosses it at
    angle ``theta`` in its middle (s = 5); B's bottom edge crosses A's right edge far away."""
    a = ClosedPath.polyline([[-10, 0], [10, 0], [10, -20], [-10, -20]])
    c, s = math.cos(theta), math.sin(theta)
    b = ClosedPath.polyline([[-5 * c, -5 * s], [5 * c, 5 * s], [5 * c + 20, 5 * s],
                             [-5 * c + 20, -5 * s]])
    return a, b


@pytest.mark.parametrize("theta", [math.pi / 2, math.pi / 3, math.pi / 6])
def test_crossing_half_length_is_d_over_sin_angle(theta: float) -> None:
    # A point u along one line is at distance |u| sin θ from the other line, so the part
    # within d is |u| < d / sin θ (the crossing is far from every segment end).
    a, b = oblique_pair(theta)
    zones = zones_of([a, b])
    z = next(z for z in zones if z.member("r0").entry < 12)
    h = D / math.sin(theta)
    ma, mb = z.member("r0"), z.member("r1")
    assert ma.entry == pytest.approx(10 - h, abs=1e-12)
    assert ma.exit == pytest.approx(10 + h, abs=1e-12)
    assert mb.entry == pytest.approx(5 - h, abs=1e-12)
    assert mb.exit == pytest.approx(5 + h, abs=1e-12)
    assert ma.stop == pytest.approx(10 - h - BRAKE, abs=1e-12)
    assert len(zones) == 2  # closed curves cross an even number of times


def test_braking_distance_formula() -> None:
    # 2 m/s, 0.5 m/s², 0.2 s: 4 / 1 + 0.4 = 4.4 m
    assert braking_distance(2.0, 0.5, 0.2) == pytest.approx(4.4)


def test_zone_across_the_wrap_around_point() -> None:
    # A's vertex 0 is the crossing point: the piece [L - d, L + d] is ONE zone with exit > L.
    a = ClosedPath.polyline([[0, 0], [10, 0], [10, -20], [-10, -20], [-10, 0]])
    _, b = oblique_pair(math.pi / 2)
    zones = zones_of([a, b])
    z = next(z for z in zones if z.member("r0").exit > a.length)
    m = z.member("r0")
    assert m.entry == pytest.approx(a.length - D)
    assert m.exit == pytest.approx(a.length + D)
    assert m.stop == pytest.approx(a.length - D - BRAKE)


def test_parallel_stretch_gives_one_long_zone() -> None:
    # A's top edge y = 0, x in [-10, 10] (s = x + 10); B's bottom edge y = 0.3, x in [-5, 5].
    # On A: within 0.5 of B's edge for |x| < 5 + √(0.5² − 0.3²) = 5.4.
    # On B (L_B = 10 + 9.7 + 10 + 9.7 = 39.4): the whole bottom edge, plus 0.2 m up each
    # vertical edge (0.3 <= y < 0.5); the stretch crosses B's s = 0.
    a = ClosedPath.polyline([[-10, 0], [10, 0], [10, -20], [-10, -20]])
    b = ClosedPath.polyline([[-5, 0.3], [5, 0.3], [5, 10], [-5, 10]])
    (z,) = zones_of([a, b])
    ma, mb = z.member("r0"), z.member("r1")
    assert (ma.entry, ma.exit) == (pytest.approx(4.6), pytest.approx(15.4))
    assert (mb.entry, mb.exit) == (pytest.approx(39.2), pytest.approx(49.6))


def test_tangent_circles_zone_around_the_tangency() -> None:
    # Circles of radius 2 at (0,0) and (4,0) touch at (2,0). A point at angle φ on the first
    # is at distance √(20 − 16 cos φ) − 2 from the second: < 0.5 iff cos φ > 13.75/16.
    a = ClosedPath.circle([0, 0], 2.0, tolerance=1e-5)
    b = ClosedPath.circle([4, 0], 2.0, tolerance=1e-5)
    (z,) = zones_of([a, b])
    phi = math.acos(13.75 / 16)
    m = z.member("r0")
    assert m.length == pytest.approx(2 * 2 * phi, rel=2e-3)
    mid = a.point_at(0.5 * (m.entry + m.exit))
    assert mid == pytest.approx([2.0, 0.0], abs=1e-3)
    assert m.exit > a.length  # the circle starts at (2, 0): the zone wraps


def test_self_crossing_path_alone_has_no_zone() -> None:
    eight = ClosedPath.polyline(figure_eight_waypoints())
    assert zones_of([eight]) == ()


def test_three_paths_through_one_point_make_one_zone() -> None:
    sc = three_loops()
    zones = find_zones(sc)
    at_origin = [
        z for z in zones
        if all(np.hypot(*r.path.point_at(0.5 * (z.member(r.name).entry + z.member(r.name).exit)))
               < 0.5 for r in sc.robots if r.name in z.names)
        and len(z.members) == 3
    ]
    assert len(at_origin) == 1
    assert at_origin[0].names == ("a", "b", "c")


def test_nearby_pieces_merge_when_the_gap_is_shorter_than_braking() -> None:
    # Two parallel B edges crossing A's top edge at x = 0 and x = 1.5: on A the pieces
    # [9.5, 10.5] and [11, 12] are 0.5 m apart: merged for braking 0.6, separate for 0.4.
    a = ClosedPath.polyline([[-10, 0], [10, 0], [10, -20], [-10, -20]])
    b = ClosedPath.polyline([[0, -5], [0, 5], [1.5, 5], [1.5, -5]])
    merged = zones_of([a, b], brake=0.6)
    apart = zones_of([a, b], brake=0.4)
    assert len(merged) == 1
    assert len(apart) == 2
    m = merged[0].member("r0")
    assert (m.entry, m.exit) == (pytest.approx(9.5), pytest.approx(12.0))


def test_whole_loop_conflict_is_a_scenario_error() -> None:
    a = ClosedPath.circle([0, 0], 2.0, tolerance=1e-3)
    b = ClosedPath.circle([0, 0], 2.3, tolerance=1e-3)
    with pytest.raises(ScenarioError, match="whole loop"):
        zones_of([a, b])


def assert_zones_sound(names, paths, radii, safety, zones, step=0.002):  # type: ignore[no-untyped-def]
    """Brute-force oracle, independent of the capsule algebra.

    Sample every path every ``step`` metres and measure the distance to the other polylines
    with shapely. Every sample closer than the clearance must lie in a zone of that robot
    shared with the other robot; every stop point must be clear of all other paths and lie
    outside every zone of its robot; every zone has at least two distinct robots.
    """
    lines = {n: shapely.LinearRing(p.vertices) for n, p in zip(names, paths, strict=True)}
    body = dict(zip(names, radii, strict=True))
    for name, path in zip(names, paths, strict=True):
        L = path.length
        s = np.arange(0.0, L, step)
        pts = shapely.points(path.point_at(s))
        mine = [z for z in zones if name in z.names]
        for z in mine:
            m = z.member(name)
            stop_pt = shapely.Point(path.point_at(m.stop))
            for o in names:
                if o != name:
                    assert stop_pt.distance(lines[o]) >= body[name] + body[o] + safety - 1e-9
            for z2 in mine:
                m2 = z2.member(name)
                assert not m2.entry < m.stop < m2.exit
                assert not m2.entry < m.stop + L < m2.exit
        for o in names:
            if o == name:
                continue
            d = body[name] + body[o] + safety
            close = shapely.distance(pts, lines[o]) < d - 1e-9
            inside = np.zeros(s.size, bool)
            for z in mine:
                if o in z.names:
                    m = z.member(name)
                    inside |= ((s >= m.entry) & (s <= m.exit)) | (s + L <= m.exit)
            assert not np.any(close & ~inside), (name, o)
    for z in zones:
        assert len(set(z.names)) == len(z.names) >= 2


@pytest.mark.parametrize("make", [two_loops, three_loops, eight_and_circle])
def test_zones_against_brute_force(make) -> None:  # type: ignore[no-untyped-def]
    sc = make()
    assert_zones_sound([r.name for r in sc.robots], [r.path for r in sc.robots],
                       [r.body_radius for r in sc.robots], sc.avoidance.safety_distance,
                       find_zones(sc))


def test_several_zones_collapsing_at_once() -> None:
    # Regression (found by hypothesis): two triangles sharing a vertex, where two zones
    # each hold two stretches of one robot; collapsing one must not corrupt the other.
    a = ClosedPath.polyline([(0.0, 0.0), (0.0, -3.0), (-3.0, 0.0)])
    b = ClosedPath.polyline([(0.0, 0.0), (0.0, 1.0), (-2.0, -3.0)])
    zones = zones_of([a, b])
    assert_zones_sound(["r0", "r1"], [a, b], [0.2, 0.2], 0.1, zones)


polygon = st.lists(st.tuples(st.floats(-8.0, 8.0), st.floats(-8.0, 8.0)), min_size=3,
                   max_size=6)


@settings(max_examples=25, deadline=None)
@given(st.lists(polygon, min_size=2, max_size=3))
def test_random_polygons_against_brute_force(polys) -> None:  # type: ignore[no-untyped-def]
    try:
        paths = [ClosedPath.polyline(p) for p in polys]
    except InputError:
        return
    if min(float(np.min(np.diff(p.cumulative))) for p in paths) < 1e-3:
        return  # sub-millimetre edges: shapely's oracle itself divides by ~0
    try:
        zones = zones_of(paths)
    except ScenarioError:
        return
    assert_zones_sound([f"r{i}" for i in range(len(paths))], paths, [0.2] * len(paths), 0.1,
                       zones, step=0.01)


def test_json_round_trip_and_bad_documents() -> None:
    zones = find_zones(two_loops())
    doc = zones_to_json(zones)
    assert doc["format"] == "persimon-zones"
    assert zones_from_json(doc) == zones
    import json

    assert zones_from_json(json.dumps(doc)) == zones
    with pytest.raises(SolutionFileError, match="format"):
        zones_from_json({"zones": []})
    bad = {"format": "persimon-zones", "zones": [{"id": 0, "robots": [
        {"name": "a", "entry": 2.0, "exit": 1.0, "stop": 0.0}]}]}
    with pytest.raises(SolutionFileError, match=r"zones\[0\]\.robots\[0\]"):
        zones_from_json(bad)
    with pytest.raises(SolutionFileError, match="not valid JSON"):
        zones_from_json("{")


def test_zone_member_lookup() -> None:
    z = Zone(0, (ZoneMember("a", 1.0, 2.0, 0.5), ZoneMember("b", 3.0, 4.0, 2.5)))
    assert z.names == ("a", "b")
    assert z.member("b").length == 1.0
    with pytest.raises(KeyError):
        z.member("c")
