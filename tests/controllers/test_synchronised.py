"""Synchronised plans (theory §12): exact rows, hand-derived optima, conflict-free crossings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from avoidance.layouts import eight_and_circle, three_loops, two_loops
from persimon.controllers import (
    Status,
    load_solution,
    solve,
    with_solution_starts,
    write_solution,
)
from persimon.controllers._laps import choose_laps
from persimon.controllers._synchronised import solve_synchronised
from persimon.errors import InfeasibleError

from ._helpers import arcs, problem, random_instance, robot


def _one_robot_cases() -> list[object]:
    # Existing one-robot minmax instances: one arc, two arcs on a self-crossing path, a
    # wrapping arc, and random multi-arc instances.
    return [
        problem(0.1, [robot("a", arcs(10.0, [[(2.0, 3.0)]]), 1.0, 0.1, 1.0, basis="aligned")]),
        problem(
            [0.1, 0.05],
            [robot("a", arcs(12.0, [[(1.0, 2.0), (6.0, 7.5)], [(9.0, 13.0)]]), 1.5, 0.2, 1.0,
                   basis="aligned")],
        ),
        random_instance(3, 6, 1),
        random_instance(11, 8, 1),
    ]


@pytest.mark.parametrize("k", range(4))
def test_one_robot_rows_reproduce_todays_minmax(k: int) -> None:
    # One robot, m = 1, no zones: the order rows are implied and the window rows are those of
    # §4.2, so the synchronised LP must land on today's optimum (independent code path).
    pb = _one_robot_cases()[k]
    # The public entry keeps today's LP (and its second stage) for one robot, bit for bit.
    same = solve(pb, "minmax", schedule="synchronised")
    assert same.predicted_max_field == solve(pb, "minmax").predicted_max_field
    # The first-stage optimum itself (no second stage trading peak within the gap).
    ref = solve(pb, "minmax", then="none")
    assert ref.status is Status.OPTIMAL
    sync = solve_synchronised(pb, "minmax")
    assert sync.status is Status.OPTIMAL, sync.message
    assert sync.predicted_max_field == pytest.approx(ref.predicted_max_field, rel=1e-9, abs=1e-9)


def _ring_pair(p: float) -> object:
    a = arcs(10.0, [[(2.0, 3.0)]])
    return problem(p, [robot("a", a, 2.0, 0.25, 1.0, basis="aligned"),
                       robot("b", a, 2.0, 0.25, 1.0, basis="aligned", index=1)])


def test_two_identical_robots_on_a_ring_hand_derived() -> None:
    # Ring L = 10 m, one point covered on [2, 3] (ℓ = 1 m), v in [0.25, 1], p = 0.2, c = 2.
    # Each robot spends d ≤ ℓ/v_min = 4 s on the arc and ≥ 9 s off it, T = 9 + d for the
    # faster one; the two gaps sum to T − d_a − d_b ≥ 9 − 4 = 5 s, and the field at the end
    # of a gap is ≥ p·gap, so the peak is ≥ p · 5/2 = 0.5, reached with d = 4 s for both and
    # the robots half a period apart (windows over an arc lose p(T−d) − c d < 0).
    sol = solve(_ring_pair(0.2), "minmax")
    assert sol.status is Status.OPTIMAL, sol.message
    assert sol.schedule == "synchronised"
    assert sol.predicted_max_field == pytest.approx(0.5, rel=1e-7)
    assert sol.period == pytest.approx(13.0, rel=1e-7)
    # One robot alone on the same ring: p (T − τ) = 0.2 · 9 at v_max off the arc.
    alone = solve(problem(0.2, [robot("a", arcs(10.0, [[(2.0, 3.0)]]), 2.0, 0.25, 1.0,
                                      basis="aligned")]), "minmax")
    assert alone.predicted_max_field == pytest.approx(1.8, rel=1e-7)
    assert sol.predicted_max_field <= alone.predicted_max_field
    # Half a period apart: positions at t = 0 differ by half a lap in time.
    a, b = sol.robots
    dt = float(b.profile.time_to(b.start) - a.profile.time_to(a.start)) % sol.period
    assert min(dt, sol.period - dt) == pytest.approx(sol.period / 2, rel=1e-6)


def test_laps_per_period_choice_and_refusal() -> None:
    a10 = arcs(10.0, [[(0.0, 1.0)]])
    a20 = arcs(20.0, [[(0.0, 1.0)]])
    pb = problem(0.1, [robot("a", a10, 1.0, 0.9, 1.0), robot("b", a20, 1.0, 0.9, 1.0, index=1)])
    # Lap times at v_max: 10 s and 20 s; (1, 1) would need a in [10, 11.1] and b in [20, 22.2].
    assert choose_laps(pb) == (2, 1)
    with pytest.raises(InfeasibleError, match=r"robots\[0\] \(a\) doing 1 lap"):
        choose_laps(pb, [1, 1])
    sol = solve(pb, "minmax", laps=[1, 1])
    assert sol.status is Status.INFEASIBLE
    assert "no common period fits the speed limits" in sol.message


LAYOUTS = {"two_loops": two_loops, "three_loops": three_loops, "eight_and_circle": eight_and_circle}


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_crossing_layouts_conflict_free_and_no_worse(name: str) -> None:
    from persimon.controllers._sync_compare import compare_schedules

    sc = LAYOUTS[name]()
    out = compare_schedules(sc, periods=20.0)
    sync = out["synchronised"]
    # Zero stops and the clearance kept, from the supervised exact run (not the LP).
    assert sync.stops == 0
    assert sync.min_distance >= sync.clearance
    # The certified peak is the simulated one (from zero, after one period it is periodic).
    assert out["synchronised_predicted"].peak == pytest.approx(sync.peak, rel=1e-3)
    tol = 1e-6 * sync.peak
    assert sync.peak <= out["margin"].peak + tol
    assert sync.peak <= out["avoid"].peak + tol
    assert sync.peak <= out["constant"].peak + tol


def _four_eights() -> object:
    """The issue's case: four figure-eights (Gerono, a = 3 m, b = 1.5 m) on a cross at
    ±2.2 m, all sharing one zone that covers 66–68 % of each loop (the issue: 63 %)."""
    import math

    from persimon.scenario import scenario_from_dict

    robots = []
    for k, (dx, dy) in enumerate([(-2.2, 0.0), (2.2, 0.0), (0.0, -2.2), (0.0, 2.2)]):
        w = [[3.0 * math.sin(2 * math.pi * i / 64) + dx,
              1.5 * math.sin(4 * math.pi * i / 64) + dy] for i in range(64)]
        robots.append({"name": f"e{k}", "path": {"waypoints": w}, "footprint": {"radius": 0.6},
                       "consumption": 2.0, "speed": {"min": 0.05, "max": 1.0},
                       "basis": {"kind": "rectangular", "count": 24}, "body_radius": 0.2})
    grid = [[x * 0.5, y * 0.5] for x in range(-12, 13) for y in range(-10, 11)]
    sc = scenario_from_dict({"points": {"xy": grid, "production": 0.05}, "robots": robots})
    # Only points the footprints cover for >= 0.5 m of path in all (a footprint's fringe
    # cannot be kept bounded at any production).
    cov = sc.coverage()
    keep = [p for i, p in enumerate(grid)
            if sum(float(a.end[k] - a.start[k]) for a in cov
                   for k in range(int(a.indptr[i]), int(a.indptr[i + 1]))) >= 0.5]
    return scenario_from_dict({"points": {"xy": keep, "production": 0.02}, "robots": robots})


def test_four_figure_eights_sharing_one_zone() -> None:
    # The motivating case: with one zone over two thirds of every loop, stop-and-go at
    # constant maximum speed settles into a round robin at full speed. The synchronised plan
    # must do at least as well, without a single stop.
    from persimon.avoidance import find_zones
    from persimon.controllers._sync_compare import supervised_run
    from persimon.controllers._sync_lp import ZONE_GUARD
    from persimon.motion import SpeedProfile

    sc = _four_eights()
    assert len(find_zones(sc)) == 1
    sol = solve(sc, "minmax")
    assert sol.status is Status.OPTIMAL, sol.message
    moved = with_solution_starts(sc, sol)
    D = 20.0 * float(sol.period)
    sync = supervised_run(moved, {r.name: r.profile for r in sol.robots}, D, "synchronised")
    const = supervised_run(moved, {r.name: SpeedProfile(r.speed.breakpoints, r.speed.v_max)
                                   for r in sc.robots}, D, "constant")
    assert sync.stops == 0
    assert sync.min_distance >= sync.clearance
    assert const.stops > 0  # the comparison is against real stop-and-go
    assert float(sol.predicted_max_field) == pytest.approx(sync.peak, rel=1e-3)
    # When the zone is saturated both are the same cyclic schedule at full speed; the plan's
    # only extra time is the rounding guard of its 4 hand-overs per period, ZONE_GUARD · T
    # each (theory §12), during which a point's field grows at most at rate p.
    guard = 4 * ZONE_GUARD * float(sol.period) * 0.02
    assert sync.peak <= const.peak + guard


def test_solution_file_round_trip_and_starts(tmp_path: Path) -> None:
    sc = two_loops()
    sol = solve(sc, "minmax")
    path = write_solution(sol, tmp_path / "s.json")
    doc = json.loads(path.read_text())
    assert doc["schedule"] == "synchronised"
    assert doc["period"] == pytest.approx(sol.period)
    back = load_solution(path, sc)
    assert back.schedule == "synchronised"
    assert back.period == pytest.approx(sol.period)
    for r, q in zip(sol.robots, back.robots, strict=True):
        assert q.start == pytest.approx(r.start)
        assert q.laps_per_period == r.laps_per_period
    moved = with_solution_starts(sc, back)
    assert [r.start for r in moved.robots] == pytest.approx([r.start for r in sol.robots])
    # An independent solution leaves the scenario's starts alone.
    indep = solve(sc, "margin")
    assert indep.schedule == "independent"
    assert with_solution_starts(sc, indep) is sc
    doc["robots"][0]["start"] = -1.0
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"robots\[0\]\.start"):
        load_solution(tmp_path / "bad.json", sc)


def test_margin_synchronised_is_conflict_free_and_stable() -> None:
    sc = two_loops()
    sol = solve(sc, "margin", schedule="synchronised")
    assert sol.status is Status.OPTIMAL, sol.message
    assert sol.stability_margin > 0
    assert sol.stats["supervised_stop_seconds"] == {"a": 0.0, "b": 0.0}
    # The common period holds for the rendered profiles.
    for r in sol.robots:
        assert r.laps_per_period * r.period == pytest.approx(sol.period, rel=1e-6)
    assert np.isfinite(sol.predicted_max_field)


def test_scenario_laps_per_period_and_time_limit() -> None:
    import dataclasses

    sc = two_loops()
    fixed = dataclasses.replace(
        sc, robots=tuple(dataclasses.replace(r, laps_per_period=2) for r in sc.robots)
    )
    # A zero time limit still carries the first start plan through one LP step.
    sol = solve(fixed, "minmax", time_limit=0.0)
    assert sol.status is Status.OPTIMAL, sol.message
    assert [r.laps_per_period for r in sol.robots] == [2, 2]
    assert sol.stats["time_limited"]
    for r in sol.robots:
        assert 2 * r.period == pytest.approx(sol.period, rel=1e-6)
    assert sol.stats["supervised_stop_seconds"] == {"a": 0.0, "b": 0.0}


def test_acceleration_limits_drive_the_cells_with_their_ramps() -> None:
    # Ring L = 10 m, one point covered on [2, 3], p = 0.2, c = 2, v in [0.25, 1], accel
    # limits 0.5 m/s². Bounds, hand-derived: (i) without limits two robots half a period
    # apart reach 0.5 at best (test above); the drivable motion lies below those cells, so a
    # drivable plan cannot cover more per second of period: >= 0.5. (ii) One constant speed
    # v for both, half a period T = 10/v apart, needs no ramp: each covering lasts 1/v s, the
    # gaps 4/v s, the field rises by p·4/v = 0.8/v and the next covering removes up to
    # (c − p)/v = 1.8/v, so 0.8/v, best 0.8 at v = 1. The plan must beat that constant plan.
    a = arcs(10.0, [[(2.0, 3.0)]])
    lim = {"max_accel": np.array([0.5]), "max_decel": np.array([0.5])}
    pb = problem(0.2, [robot("a", a, 2.0, 0.25, 1.0, **lim),
                       robot("b", a, 2.0, 0.25, 1.0, index=1, **lim)])
    sol = solve(pb, "minmax")
    assert sol.status is Status.OPTIMAL, sol.message
    assert sol.schedule == "synchronised"
    assert 0.5 - 1e-9 <= sol.predicted_max_field < 0.8
    assert "drivable with the acceleration limits" in sol.message
    for r in sol.robots:
        assert r.limited  # the limits travel with the plan: tools drive r.motion
        assert 0.0 < r.motion.peak_accel <= 0.5 + 1e-12  # real ramps, within the limit
        assert r.motion.peak_decel <= 0.5 + 1e-12
        assert r.laps_per_period * r.motion.period == pytest.approx(sol.period, rel=1e-9)


def test_acceleration_limits_on_a_crossing_layout_drive_without_a_stop() -> None:
    # Two circles crossing twice, with 0.5 m/s² limits: the plan's drivable motions (what
    # the robots drive, ramps and all) run under braking stop-and-go from the written starts
    # without a stop, and the exact simulation of that run reaches the certified peak.
    from persimon.controllers._sync_compare import supervised_run
    from persimon.scenario import scenario_from_dict, scenario_to_dict

    doc = scenario_to_dict(two_loops())
    for r in doc["robots"]:
        r["speed"] |= {"max_accel": 0.5, "max_decel": 0.5}
    sc = scenario_from_dict(doc)
    sol = solve(sc, "minmax")
    assert sol.status is Status.OPTIMAL, sol.message
    assert all(r.limited for r in sol.robots)
    run = supervised_run(with_solution_starts(sc, sol), {r.name: r.motion for r in sol.robots},
                         20.0 * float(sol.period), "synchronised")
    assert run.stops == 0
    assert run.min_distance >= run.clearance
    assert run.peak == pytest.approx(float(sol.predicted_max_field), rel=1e-3)
