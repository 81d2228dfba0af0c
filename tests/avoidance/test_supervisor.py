"""The supervisor: safety on the exact trajectories, progress, starts in zones, deadlock."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from persimon.avoidance import (
    Supervisor,
    Zone,
    ZoneMember,
    braking_of,
    find_zones,
    min_distance_exact,
    supervise,
)
from persimon.avoidance._margin import zone_waiting_bounds
from persimon.errors import DeadlockError, InputError, ScenarioError
from persimon.motion import SpeedProfile, Trajectory
from persimon.scenario import scenario_from_dict

from .layouts import eight_and_circle, three_loops, two_loops

LAYOUTS = [two_loops, three_loops, eight_and_circle]
POLICIES = Supervisor.policies


def max_speed_profiles(sc):  # type: ignore[no-untyped-def]
    return {r.name: SpeedProfile.constant(r.path.length, float(np.max(r.speed.v_max)))
            for r in sc.robots}


def clearance(sc, a, b):  # type: ignore[no-untyped-def]
    return a.body_radius + b.body_radius + sc.avoidance.safety_distance


def check_exclusive(sc, run):  # type: ignore[no-untyped-def]
    """At most one robot inside each zone at any time, from the trajectories alone."""
    lengths = {r.name: r.path.length for r in sc.robots}
    for z in run.zones:
        spans = []
        for m in z.members:
            tr = run.trajectories[m.name]
            L = lengths[m.name]
            k0 = math.floor((tr.s[0] - m.exit) / L)
            k1 = math.ceil(tr.s[-1] / L)
            for k in range(k0, k1 + 1):
                a, b = m.entry + k * L, m.exit + k * L
                if b <= tr.s[0] or a >= tr.s[-1]:
                    continue
                # inside while entry < s < exit: from the last time at entry to the first
                # time at exit
                t_in = float(tr.last_time_at(a)) if a > tr.s[0] else tr.t[0]
                t_out = float(tr.time_at(b)) if b < tr.s[-1] else tr.t[-1]
                spans.append((max(t_in, tr.t[0]), min(t_out, tr.t[-1]), m.name))
        spans.sort()
        for (a0, a1, na), (b0, _b1, nb) in itertools.pairwise(spans):
            assert b0 >= a1 - 1e-9, (z.id, na, nb, a0, a1, b0)


def check_run(sc, profiles, run, policy):  # type: ignore[no-untyped-def]
    """Safety, progress and the per-lap waiting bound of one supervised run."""
    zones = run.zones
    names = [r.name for r in sc.robots]
    handicaps = None
    if policy == "tightest-margin":
        from persimon.avoidance._margin import robot_margins

        sup = Supervisor(zones, policy, margins=robot_margins(sc, profiles))
        handicaps = sup.handicaps(names, [profiles[n].period for n in names])
    # The run brakes and restarts at the scenario's limits: the bound counts those losses.
    W = zone_waiting_bounds(zones, profiles, policy=policy, handicaps=handicaps,
                            braking=braking_of(sc))
    check_exclusive(sc, run)
    for i, a in enumerate(sc.robots):
        for b in sc.robots[i + 1:]:
            d = run.min_distance[a.name][b.name]
            assert d >= clearance(sc, a, b) - 1e-9, (a.name, b.name, d)
        delta = sum(w for (_, n), w in W.items() if n == a.name)
        first = max([w for (_, n), w in W.items() if n == a.name], default=0.0)
        per_lap = run.stop_time_per_lap(a.name, a.start, a.path.length)
        # Every wait at one zone is bounded by W; each zone is requested once per lap
        # (lap 0 may also hold the wait of a robot that starts before an entry).
        for s in run.stops[a.name]:
            assert s.duration_s <= W[(s.zone_id, a.name)] + 1e-9
        assert np.all(per_lap[1:] <= delta + 1e-9)
        assert per_lap[0] <= delta + first + 1e-9
        # No starvation: each lap takes at most T + Δ (plus one initial wait).
        T = profiles[a.name].period
        expect = math.floor((run.duration - first) / (T + delta) - 1e-9)
        assert run.laps_completed[a.name] >= expect
        # Waiting robots stop only at stop points (or where they start).
        stops_at = [z.member(a.name).stop for z in zones if a.name in z.names]
        L = a.path.length
        for s in run.stops[a.name]:
            # request point + braking distance: the stop point up to rounding (1e-9 m)
            at_stop = any(abs((s.where_s - p + L / 2) % L - L / 2) < 1e-9 for p in stops_at)
            assert at_stop or math.isclose(s.where_s, a.start), (a.name, s)


@pytest.mark.parametrize("policy", POLICIES)
@pytest.mark.parametrize("make", LAYOUTS)
def test_long_runs_are_safe_and_live(make, policy) -> None:  # type: ignore[no-untyped-def]
    sc = make()
    profiles = max_speed_profiles(sc)
    run = supervise(sc, profiles, 3000.0, policy=policy)
    assert sum(len(v) for v in run.stops.values()) > 0  # the layouts do contend
    check_run(sc, profiles, run, policy)


def test_min_distance_is_exact_against_dense_sampling() -> None:
    # Oracle: sample both trajectories every 1 ms with the geometry package's point_at; the
    # exact minimum is at most the sampled one and at most (1 m/s · 1 ms) · 2 below it.
    sc = eight_and_circle()
    run = supervise(sc, max_speed_profiles(sc), 60.0)
    a, b = sc.robots
    ta, tb = run.trajectories[a.name], run.trajectories[b.name]
    t = np.arange(0.0, 60.0, 1e-3)
    pa = a.path.point_at(ta.position(t))
    pb = b.path.point_at(tb.position(t))
    sampled = float(np.min(np.hypot(*(pa - pb).T)))
    exact, when = min_distance_exact(a.path, ta, b.path, tb)
    assert exact <= sampled + 1e-12
    assert sampled - exact <= 2e-3
    p_at = np.hypot(*(a.path.point_at(ta.position(when)) - b.path.point_at(tb.position(when))))
    assert float(p_at) == pytest.approx(exact, abs=1e-9)


def test_stops_are_physical_ramps_in_the_exact_trajectory() -> None:
    # Constant 1 m/s profiles, the default limits d = a = 1 m/s² (braking_deceleration): a
    # robot that must stop brakes at -1 m/s² to rest exactly at its stop point, waits, and
    # re-accelerates at +1 m/s² back to 1 m/s; the speed is continuous everywhere.
    sc = two_loops()
    profiles = max_speed_profiles(sc)
    run = supervise(sc, profiles, 200.0)
    assert sum(len(v) for v in run.stops.values()) > 0
    for r in sc.robots:
        tr = run.trajectories[r.name]
        assert isinstance(tr, Trajectory)
        assert tr.t[0] == 0.0
        assert tr.t[-1] == pytest.approx(200.0)
        dt = np.diff(tr.t)
        np.testing.assert_allclose(tr.v[:-1] + tr.a[:-1] * dt, tr.v[1:], atol=1e-9)
        assert np.max(np.abs(tr.a)) <= 1.0 * (1 + 1e-9)
        assert np.max(tr.v) <= profiles[r.name].speed[0] * (1 + 1e-9)
        # Time lost = elapsed time - distance / speed (the unimpeded robot's time to where
        # this one got), and the stops account for all of it.
        lost = 200.0 - (tr.s[-1] - tr.s[0]) / profiles[r.name].speed[0]
        assert run.stop_time(r.name) == pytest.approx(lost, abs=1e-8)
        for s in run.stops[r.name]:
            # each stop begins at its request (braking point) and the robot never passes the
            # stop point before it is granted: where it rests, it rests at the stop point
            assert float(tr.position(s.at_t)) <= s.where_s + 1e-9
        rest = (tr.v[:-1] == 0) & (dt > 0) & (tr.a[:-1] == 0)
        for k in np.flatnonzero(rest):
            assert any(abs(tr.s[k] - s.where_s) < 1e-9 for s in run.stops[r.name])


def _zone_sc(start_a: float, start_b: float):  # type: ignore[no-untyped-def]
    # Two squares crossing at right angles (see test_zones.oblique_pair): zone on a at
    # s in [9.5, 10.5] (stop 8.9), on b at [4.5, 5.5] (stop 3.9).
    doc = {
        "points": {"xy": [[0.0, -10.0]], "production": 0.01},
        "robots": [
            {"name": "a", "path": {"waypoints": [[-10, 0], [10, 0], [10, -20], [-10, -20]]},
             "footprint": {"radius": 1.0}, "consumption": 1.0, "speed": {"min": 0.5, "max": 1.0},
             "start": start_a},
            {"name": "b", "path": {"waypoints": [[0, -5], [0, 5], [20, 5], [20, -5]]},
             "footprint": {"radius": 1.0}, "consumption": 1.0, "speed": {"min": 0.5, "max": 1.0},
             "start": start_b},
        ],
    }
    return scenario_from_dict(doc)


def test_robot_starting_inside_a_zone_holds_it() -> None:
    # a starts at s = 10 (centre of the zone), b at 3.9 = its stop point: b starts at rest
    # there and waits until a leaves at s = 10.5 (0.5 s at 1 m/s), then re-accelerates at
    # 1 m/s² to 1 m/s (1 s over 0.5 m, where the unimpeded robot takes 0.5 s): it loses
    # 0.5 + v/(2a) = 1.0 s.
    sc = _zone_sc(10.0, 3.9)
    run = supervise(sc, max_speed_profiles(sc), 30.0)
    assert run.stops["a"] == ()
    (stop,) = [s for s in run.stops["b"] if s.at_t < 1.0]
    assert stop.at_t == pytest.approx(0.0)
    assert stop.duration_s == pytest.approx(1.0)
    assert stop.where_s == pytest.approx(3.9)
    tr = run.trajectories["b"]
    assert float(tr.speed_at(0.25)) == 0.0
    assert float(tr.position(0.5)) == pytest.approx(3.9)
    assert float(tr.speed_at(1.0)) == pytest.approx(0.5)  # half-way up the ramp
    assert run.min_distance["a"]["b"] >= 0.5 - 1e-9


def test_robot_starting_in_the_braking_stretch_waits_where_it_starts() -> None:
    # a inside the zone at 9.6 (leaves after 0.9 s); b at 4.2, past its stop point (3.9),
    # before its entry (4.5): it requests at t = 0, starts at rest where it is, waits 0.9 s
    # and ramps up 1 s over 0.5 m (0.5 s at 1 m/s): 0.9 + 0.5 = 1.4 s lost.
    sc = _zone_sc(9.6, 4.2)
    run = supervise(sc, max_speed_profiles(sc), 30.0)
    first = run.stops["b"][0]
    assert (first.at_t, first.where_s) == (pytest.approx(0.0), pytest.approx(4.2))
    assert first.duration_s == pytest.approx(1.4)
    assert run.min_distance["a"]["b"] >= 0.5 - 1e-9


def test_a_full_stop_loses_the_wait_plus_v_over_2d_plus_v_over_2a() -> None:
    # b starts at its braking point 3.4 = stop 3.9 - v²/(2d) (v = 1 m/s, d = 1 m/s²); a at
    # 9.0, past its own braking point, asks first (t = 0) and holds the zone until it leaves
    # at 10.5 (t = 1.5). b brakes 1 s to rest at 3.9 (t = 1), waits 0.5 s, re-accelerates
    # 1 s over 0.5 m (a = 1 m/s²): at 4.4 at t = 2.5 where the unimpeded robot is at t = 1.
    # Lost: 0.5 + v/(2d) + v/(2a) = 1.5 s.
    sc = _zone_sc(9.0, 3.4)
    run = supervise(sc, max_speed_profiles(sc), 30.0)
    (stop,) = [s for s in run.stops["b"] if s.at_t < 5.0]
    assert stop.at_t == pytest.approx(0.0)
    assert stop.where_s == pytest.approx(3.9)
    assert stop.duration_s == pytest.approx(1.5)
    tr = run.trajectories["b"]
    assert float(tr.position(1.0)) == pytest.approx(3.9)
    assert float(tr.speed_at(0.5)) == pytest.approx(0.5)  # braking: 1 - 0.5
    assert float(tr.speed_at(1.25)) == 0.0
    assert float(tr.speed_at(2.0)) == pytest.approx(0.5)  # restarting: 0 + 0.5
    assert float(tr.position(2.5)) == pytest.approx(4.4)


def test_a_grant_while_braking_restarts_from_the_speed_left() -> None:
    # As above with a at 9.6 (leaves at t = 0.9): b, braking since t = 0 from 1 m/s, is
    # granted at 0.9 s at speed 0.1 m/s, s = 3.4 + 0.9 - 0.9²/2 = 3.895, never at rest;
    # it re-accelerates 0.9 s over (1 - 0.01)/2 = 0.495 m: at 4.39 at t = 1.8, where the
    # unimpeded robot is at 0.99 s. Lost 0.81 s = Δv²/(2dv) + Δv²/(2av) with Δv = 0.9.
    sc = _zone_sc(9.6, 3.4)
    run = supervise(sc, max_speed_profiles(sc), 30.0)
    (stop,) = [s for s in run.stops["b"] if s.at_t < 5.0]
    assert stop.duration_s == pytest.approx(0.81)
    tr = run.trajectories["b"]
    assert float(tr.speed_at(0.9)) == pytest.approx(0.1)
    assert float(tr.position(0.9)) == pytest.approx(3.895)
    assert float(np.min(tr.speed_at(np.linspace(0.0, 5.0, 501)))) == pytest.approx(0.1)
    assert float(tr.position(1.8)) == pytest.approx(4.39)


def test_two_robots_starting_inside_one_zone_is_an_input_error() -> None:
    sc = _zone_sc(10.0, 5.0)
    with pytest.raises(ScenarioError, match=r"robots 'a' and 'b' both start inside zone 0"):
        supervise(sc, max_speed_profiles(sc), 10.0)


def test_deadlock_detector_fires_on_a_broken_zone_table() -> None:
    # Overlapping zones (invalid: a stop point inside another zone): a holds Z0 from s = 1
    # and reaches its stop for Z1 at s = 3 while b holds Z1 and reaches its stop for Z0 at
    # s = 3 too. Each waits for the other: a cycle, reported instead of hanging.
    zones = (
        Zone(0, (ZoneMember("a", 1.5, 5.0, 1.0), ZoneMember("b", 3.5, 6.0, 3.0))),
        Zone(1, (ZoneMember("a", 3.5, 6.0, 3.0), ZoneMember("b", 1.5, 5.0, 1.0))),
    )
    prof = SpeedProfile.constant(20.0, 1.0)
    sup = Supervisor(zones, "fcfs")
    with pytest.raises(DeadlockError, match=r"a waits for zone 1 held by b.*b waits for zone 0"
                                            r" held by a|b waits for zone 0 held by a.*a waits"):
        sup.run(["a", "b"], [prof, prof], [0.0, 0.0], 100.0)


def test_bad_inputs() -> None:
    sc = two_loops()
    profiles = max_speed_profiles(sc)
    with pytest.raises(InputError, match="policy must be one of"):
        supervise(sc, profiles, 10.0, policy="random")
    with pytest.raises(InputError, match="no speed profile for robot"):
        supervise(sc, {"a": profiles["a"]}, 10.0)
    with pytest.raises(InputError, match="duration must be a time > 0 s"):
        supervise(sc, profiles, -1.0)
    with pytest.raises(InputError, match="path of length"):
        supervise(sc, {"a": SpeedProfile.constant(1.0, 1.0), "b": profiles["b"]}, 10.0)


def test_tightest_margin_favours_the_tightest_robot() -> None:
    # Three robots through one point: with explicit margins, the tightest robot (c) waits
    # no more than under FCFS, and the loosest one (a) no less.
    sc = three_loops()
    profiles = max_speed_profiles(sc)
    fcfs = supervise(sc, profiles, 2000.0)
    tm = supervise(sc, profiles, 2000.0, policy="tightest-margin",
                   margins={"a": 1.0, "b": 0.5, "c": 0.0}, ageing=20.0)
    assert tm.stop_time("c") <= fcfs.stop_time("c")
    assert tm.stop_time("a") >= fcfs.stop_time("a")
    check_run_margins = zone_waiting_bounds(
        tm.zones, profiles, policy="tightest-margin", braking=braking_of(sc),
        handicaps=Supervisor(tm.zones, "tightest-margin", margins={"a": 1.0, "b": 0.5, "c": 0.0},
                             ageing=20.0).handicaps(["a", "b", "c"], [1, 1, 1]))
    for name in ("a", "b", "c"):
        for s in tm.stops[name]:
            assert s.duration_s <= check_run_margins[(s.zone_id, name)] + 1e-9


circle = st.tuples(st.floats(-2.5, 2.5), st.floats(-2.5, 2.5), st.floats(1.2, 3.0),
                   st.floats(0.3, 1.0), st.floats(0.0, 1.0))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(circle, min_size=2, max_size=3), st.sampled_from(POLICIES))
def test_random_circle_layouts(circles, policy) -> None:  # type: ignore[no-untyped-def]
    robots = []
    for i, (x, y, rad, v, u) in enumerate(circles):
        robots.append({
            "name": f"r{i}", "path": {"circle": {"center": [x, y], "radius": rad},
                                      "tolerance": 0.02},
            "footprint": {"radius": 0.5}, "consumption": 1.0,
            "speed": {"min": 0.2, "max": v}, "basis": {"kind": "rectangular", "count": 4},
            "start": u * 2 * math.pi * rad * 0.99,
        })
    sc = scenario_from_dict({"points": {"xy": [[0.0, 0.0]], "production": 0.01},
                             "robots": robots})
    try:
        zones = find_zones(sc)
        profiles = max_speed_profiles(sc)
        T = max(p.period for p in profiles.values())
        run = supervise(sc, profiles, 25 * T, policy=policy, zones=zones)
    except ScenarioError as e:  # whole-loop conflicts or two starts inside one zone
        error = str(e)
    else:
        check_run(sc, profiles, run, policy)
        return
    assert "whole loop" in error or "both start inside" in error


@pytest.mark.parametrize("make", LAYOUTS)
def test_without_the_supervisor_the_layouts_collide(make) -> None:  # type: ignore[no-untyped-def]
    # Guards the safety tests against vacuity: the unsupervised exact trajectories come
    # closer than the clearance, and the exclusivity oracle notices.
    sc = make()
    p = max_speed_profiles(sc)
    trs = {r.name: Trajectory.from_profile(p[r.name], r.start, 600.0) for r in sc.robots}
    closest = min(
        min_distance_exact(a.path, trs[a.name], b.path, trs[b.name])[0]
        - clearance(sc, a, b)
        for i, a in enumerate(sc.robots) for b in sc.robots[i + 1:]
    )
    assert closest < 0
    from types import SimpleNamespace

    with pytest.raises(AssertionError):
        check_exclusive(sc, SimpleNamespace(zones=find_zones(sc), trajectories=trs))


polygon = st.lists(st.tuples(st.floats(-10.0, 10.0), st.floats(-10.0, 10.0)), min_size=3,
                   max_size=6)


# Found by this test (round 8): r2's request point fell a rounding error before its start at
# s = 0, where `%` returned L itself, so the request fired a lap late and r2 drove into the
# zone r1 had been granted.
_LATE_REQUEST = [
    ([(0.0, 0.0), (0.0, 1.0), (1.0, 0.0)], [1.0, 1.0, 1.0], 0.0),
    ([(0.0, -1.0), (0.0, 0.0), (1.0, 0.0)], [1.0, 1.0, 1.0], 0.0),
    ([(2.0, 1.0), (0.0, 0.0), (1.0, 0.0)], [1.0, 1.0, 0.5], 0.0),
]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(polygon, st.lists(st.floats(0.3, 1.0), min_size=3, max_size=3),
                          st.floats(0.0, 1.0)), min_size=2, max_size=3),
       st.sampled_from(POLICIES))
@example(_LATE_REQUEST, "fcfs")
@example(_LATE_REQUEST, "tightest-margin")
def test_random_polylines_and_profiles(robots, policy) -> None:  # type: ignore[no-untyped-def]
    # Random (possibly self-crossing) polygons and random 3-cell speed profiles.
    from persimon.geometry import ClosedPath

    docs = []
    for i, (pts, _speeds, u) in enumerate(robots):
        try:
            length = ClosedPath.polyline(pts).length
        except InputError:
            event("degenerate")
            return  # degenerate polygon (repeated points): not a path
        if length < 2.0:
            return
        docs.append({
            "name": f"r{i}", "path": {"waypoints": [list(p) for p in pts]},
            "footprint": {"radius": 0.5}, "consumption": 1.0,
            "speed": {"min": 0.2, "max": 1.0}, "basis": {"kind": "rectangular", "count": 3},
            "start": u * length * 0.99,
        })
    try:
        sc = scenario_from_dict({"points": {"xy": [[0.0, 0.0]], "production": 0.01},
                                 "robots": docs})
    except ScenarioError:
        return
    profiles = {}
    for r, (_pts, speeds, _u) in zip(sc.robots, robots, strict=True):
        profiles[r.name] = SpeedProfile(np.linspace(0.0, r.path.length, 4), speeds)
    try:
        run = supervise(sc, profiles, 20 * max(p.period for p in profiles.values()),
                        policy=policy)
    except ScenarioError as e:
        error = str(e)
    else:
        event(f"zones: {len(run.zones)}, stops: {sum(len(v) for v in run.stops.values()) > 0}")
        check_run(sc, profiles, run, policy)
        return
    event("rejected: " + ("whole loop" if "whole loop" in error else "starts"))
    assert "whole loop" in error or "both start inside" in error


@pytest.mark.parametrize("policy", POLICIES)
@pytest.mark.parametrize("make", LAYOUTS)
def test_long_runs_starting_inside_and_before_a_zone(make, policy) -> None:  # type: ignore[no-untyped-def]
    # Robot 0 starts in the middle of its first zone (it holds it at t = 0), robot 1 between
    # the stop point and the entry of the same zone (it requests at t = 0 and waits there).
    import dataclasses

    sc = make()
    z = find_zones(sc)[0]
    m0, m1 = z.members[0], z.members[1]
    robots = list(sc.robots)
    i0 = next(i for i, r in enumerate(robots) if r.name == m0.name)
    i1 = next(i for i, r in enumerate(robots) if r.name == m1.name)
    L0, L1 = robots[i0].path.length, robots[i1].path.length
    robots[i0] = dataclasses.replace(robots[i0], start=(0.5 * (m0.entry + m0.exit)) % L0)
    before = m1.entry - 0.5 * ((m1.entry - m1.stop) % L1)
    robots[i1] = dataclasses.replace(robots[i1], start=before % L1)
    sc = dataclasses.replace(sc, robots=tuple(robots))
    profiles = max_speed_profiles(sc)
    run = supervise(sc, profiles, 2000.0, policy=policy)
    first = run.stops[m1.name][0]
    assert first.at_t == 0.0
    assert first.where_s == pytest.approx(robots[i1].start)
    assert run.stops[m0.name] == () or run.stops[m0.name][0].at_t > 0
    check_run(sc, profiles, run, policy)


def test_a_run_ending_during_a_wait_still_spans_the_whole_duration() -> None:
    sc = two_loops()
    profiles = max_speed_profiles(sc)
    first = supervise(sc, profiles, 400.0)
    # the run ends in the middle of a robot's first rest at a stop point
    name, tr0 = next((n, tr) for n, tr in first.trajectories.items()
                     if np.any((tr.v[:-1] == 0) & (np.diff(tr.s) == 0)))
    k = int(np.flatnonzero((tr0.v[:-1] == 0) & (np.diff(tr0.s) == 0))[0])
    stop = next(s for s in first.stops[name] if s.at_t <= tr0.t[k] and s.where_s == tr0.s[k])
    duration = 0.5 * (tr0.t[k] + tr0.t[k + 1])
    run = supervise(sc, profiles, duration)
    for r in sc.robots:
        tr = run.trajectories[r.name]
        assert tr.t[0] == 0.0
        assert tr.t[-1] == duration
    waiting = [n for n, stops in run.stops.items() if stops and stops[-1].at_t == stop.at_t]
    assert waiting, "the robot waiting at the end keeps its final stop"
    tr = run.trajectories[waiting[0]]
    assert tr.s[-1] == tr.s[-2]
    assert tr.v[-1] == 0.0


def test_request_clamped_to_the_zones_own_exit_fires_after_the_release() -> None:
    # Found by test_random_polylines_and_profiles: two back-and-forth segments on one line
    # (loops of 4 m, overlapping over 1 m), one zone covering most of each loop. r1's request
    # point is clamped to its own exit (stop 1.9 - D' 0.4 = 1.4999999999999996 vs exit 1.5):
    # fired before the release, r1 granted itself the next passage while r0 was let in.
    robots = [([(0.0, 0.0), (0.0, 1.0), (0.0, 2.0)], [1.0, 1.0, 1.0]),
              ([(0.0, 1.0), (0.0, 2.0), (0.0, 3.0)], [1.0, 1.0, 1.0])]
    docs = [{"name": f"r{i}", "path": {"waypoints": [list(p) for p in pts]},
             "footprint": {"radius": 0.5}, "consumption": 1.0,
             "speed": {"min": 0.2, "max": 1.0}, "basis": {"kind": "rectangular", "count": 3},
             "start": 0.0} for i, (pts, _) in enumerate(robots)]
    sc = scenario_from_dict({"points": {"xy": [[0.0, 0.0]], "production": 0.01},
                             "robots": docs})
    profiles = {r.name: SpeedProfile(np.linspace(0.0, r.path.length, 4), sp)
                for r, (_, sp) in zip(sc.robots, robots, strict=True)}
    run = supervise(sc, profiles, 80.0, policy="fcfs")
    check_run(sc, profiles, run, "fcfs")
    # r1 must now wait for r0 at its stop point (1.9 m) every lap after the first.
    assert len(run.stops["r1"]) >= 9
    assert run.min_distance["r0"]["r1"] > 0.0
