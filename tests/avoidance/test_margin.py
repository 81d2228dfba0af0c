"""Margin accounting: holding times, waiting bounds, guaranteed margin, planning."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.avoidance import braking_of, find_zones, supervise
from persimon.avoidance._margin import (
    avoidance_plan,
    guaranteed_margin,
    holding_times,
    margin_with_waiting,
    plan_with_avoidance,
    slowest_profiles,
    worst_case_waiting,
    zone_waiting_bounds,
)
from persimon.controllers import solve, stability_margin
from persimon.errors import InputError
from persimon.motion import SpeedProfile
from persimon.sim import simulate

from ._oracle import oracle_margin_with_waiting
from .layouts import eight_and_circle, three_loops, two_loops
from .test_supervisor import _zone_sc, max_speed_profiles

LAYOUTS = [two_loops, three_loops, eight_and_circle]


def test_braking_and_restart_losses_hand_derived() -> None:
    # The scenario's limits d = a = 1 m/s² at v = 1 m/s: braking distance D' = 0.5 m. Both
    # robots start past their request points (stop − 0.5 m) and ask at t = 0; a (at its stop,
    # 0.6 m from the entry) goes first and holds the zone to its exit, 1.6 s. b, 1 mm before
    # its stop point, brakes over 1 mm (rest at 2 ms), waits to t = 1.6 s and restarts:
    # lost = (1.6 − 0.002) at rest + 0.001 braking loss (D'/v) + 0.5 restart loss (v/2a).
    sc = _zone_sc(8.9, 3.899)
    run = supervise(sc, max_speed_profiles(sc), 5.0)
    (s,) = run.stops["b"]
    assert s.duration_s == pytest.approx(1.598 + 0.001 + 0.5)
    # The bound: H = (0.6 + 1.0) m / 1 m/s + max(D'/v, v/2a) = 1.6 + 0.5 s, plus b's own
    # losses D'/v + v/2a = 1 s, per zone: W = 3.1 s >= 2.099 s.
    zones = find_zones(sc)
    brk = braking_of(sc)
    H = holding_times(zones, max_speed_profiles(sc), brk)
    assert all(h == pytest.approx(2.1) for h in H.values())
    W = zone_waiting_bounds(zones, max_speed_profiles(sc), braking=brk)
    assert all(w == pytest.approx(3.1) for w in W.values())
    assert s.duration_s <= W[(s.zone_id, "b")]


def test_holding_times_and_fcfs_bound_hand_derived() -> None:
    # Perpendicular crossings, clearance 0.5, braking 0.6 at 1 m/s: every stretch runs
    # from stop to exit over 0.6 + 1.0 m, H = 1.6 s. Two zones, one other robot each:
    # Δ = 1.6 + 1.6 = 3.2 s per lap.
    sc = _zone_sc(0.0, 0.0)
    zones = find_zones(sc)
    p = max_speed_profiles(sc)
    H = holding_times(zones, p)
    assert len(zones) == 2
    assert all(h == pytest.approx(1.6) for h in H.values())
    assert worst_case_waiting(zones, p) == pytest.approx({"a": 3.2, "b": 3.2})
    # at half speed everything doubles
    half = {n: SpeedProfile.constant(q.length, 0.5) for n, q in p.items()}
    assert worst_case_waiting(zones, half) == pytest.approx({"a": 6.4, "b": 6.4})


def test_fcfs_bound_is_attained() -> None:
    # Instantaneous stops (braking=None): a requests at its stop point at t = 0 and holds the
    # zone until its exit (1.6 s); b reaches its stop 1 ms later and waits 1.599 s: the
    # bound H = 1.6 s is tight.
    sc = _zone_sc(8.9, 3.899)
    run = supervise(sc, max_speed_profiles(sc), 5.0, braking=None)
    (s,) = run.stops["b"]
    assert s.duration_s == pytest.approx(1.599)
    # a run that ends while b waits: the wait is cut at the end, the trajectory reaches it
    short = supervise(sc, max_speed_profiles(sc), 1.0, braking=None)
    (s,) = short.stops["b"]
    assert s.duration_s == pytest.approx(0.999)
    tr = short.trajectories["b"]
    assert tr.t[-1] == pytest.approx(1.0)
    assert tr.s[-1] == pytest.approx(3.9)


def test_controllers_margin_lp_with_waiting_matches_an_independent_oracle() -> None:
    # Second method (tests/avoidance/_oracle.py, scipy linprog on its own matrices): the
    # waiting-aware LP on the same rectangular cells must reach persimon.controllers.solve's
    # optimum, with Δ = 0 and with Δ > 0 (Charnes–Cooper with t = 1/(T + Δ)).
    for make in LAYOUTS:
        sc = make()
        for delta in (0.0, 2.5):
            waiting = {r.name: delta * (k + 1) for k, r in enumerate(sc.robots)}
            m, profiles = oracle_margin_with_waiting(sc, waiting)
            sol = solve(sc, waiting_per_lap=waiting, then="none")  # the LP vertex itself
            assert m == pytest.approx(sol.stability_margin, rel=1e-7, abs=1e-9)
            got = margin_with_waiting(sc, {r.name: r.profile for r in sol.robots}, waiting)
            assert got == pytest.approx(m, rel=1e-7, abs=1e-9)
        assert stability_margin(sc, [profiles[r.name] for r in sc.robots]) == pytest.approx(
            margin_with_waiting(sc, profiles, {}))


def test_waiting_lowers_the_margin_monotonically() -> None:
    sc = two_loops()
    p = max_speed_profiles(sc)
    m0 = margin_with_waiting(sc, p, {})
    assert m0 == pytest.approx(stability_margin(sc, [p[r.name] for r in sc.robots]))
    m1 = margin_with_waiting(sc, p, {"a": 1.0, "b": 1.0})
    m2 = margin_with_waiting(sc, p, {"a": 5.0, "b": 5.0})
    assert m0 > m1 > m2
    g, w = guaranteed_margin(sc, p)
    assert g < m0
    assert g == pytest.approx(margin_with_waiting(sc, p, w))


@pytest.mark.parametrize("make", LAYOUTS)
def test_guaranteed_margin_against_the_simulated_field(make) -> None:  # type: ignore[no-untyped-def]
    # From a high initial field Z0 (never reaching 0 in the window), every complete lap of
    # robot r (at most T_r + Δ_r long) consumes c_r τ_r at q, so after w seconds
    #     Z(w) <= Z0 − e_guar(q) w + Σ_r c_r τ_r(q),
    # e_guar(q) = Σ_r c_r τ_r/(T_r + Δ_r) − p. Checked with the exact simulator on the
    # supervised trajectories (stops included, the footprint acting while waiting).
    sc = make()
    plan = avoidance_plan(sc)
    assert plan.guaranteed_margin > 0
    run = supervise(sc, plan.profiles, 1500.0)
    Z0 = 1e4
    res = simulate(sc, run.trajectories, 1500.0, initial_field=Z0)
    taus = [np.asarray(a.tau(plan.profiles[r.name])) for r, a in zip(sc.robots, sc.coverage(),
                                                                   strict=True)]
    c = [np.asarray(r.consumption) for r in sc.robots]
    e_guar = sum(ci * ti / (plan.profiles[r.name].period + plan.waiting[r.name])
                 for ci, ti, r in zip(c, taus, sc.robots, strict=True)) - sc.points.production
    slack = sum(ci * ti for ci, ti in zip(c, taus, strict=True))
    bound = Z0 - e_guar * 1500.0 + slack
    assert np.all(res.final_field <= bound + 1e-6)
    # it decays: the whole field drops by at least B_guar·w − max Σ c τ
    assert res.final_field.max() <= Z0 - plan.guaranteed_margin * 1500.0 + slack.max()
    assert res.final_field.max() < Z0


@pytest.mark.parametrize("make", LAYOUTS)
def test_plan_with_avoidance_is_consistent(make) -> None:  # type: ignore[no-untyped-def]
    sc = make()
    plan = avoidance_plan(sc)
    g, w = guaranteed_margin(sc, plan.profiles)
    assert g == pytest.approx(plan.guaranteed_margin)
    for n in w:
        assert w[n] <= plan.waiting[n] + 1e-9
    # planning with waiting beats the plain optimum's guarantee (or ties)
    plain = {r.name: r.profile for r in solve(sc).robots}
    assert plan.guaranteed_margin >= guaranteed_margin(sc, plain)[0] - 1e-9
    assert plan.guaranteed_margin <= plan.nominal_margin


@pytest.mark.parametrize("policy", ["fcfs", "tightest-margin"])
def test_any_controller_bound_dominates(policy: str) -> None:
    # The "any" bound (others at their minimum speed) is valid for every controller in the
    # limits: it dominates the profile bound of the plan, of max speeds and of min speeds.
    sc = three_loops()
    plan = avoidance_plan(sc, bound="any", policy=policy)
    assert len(plan.history) == 1
    zones = find_zones(sc)
    for profiles in (plan.profiles, max_speed_profiles(sc), slowest_profiles(sc)):
        w = worst_case_waiting(zones, profiles, policy="fcfs")
        for n in w:
            assert w[n] <= plan.waiting[n] + 1e-9
    assert plan.guaranteed_margin == pytest.approx(
        margin_with_waiting(sc, plan.profiles, plan.waiting))


def test_plan_bad_options() -> None:
    sc = two_loops()
    with pytest.raises(InputError, match="objective 'margin' only"):
        plan_with_avoidance(sc, objective="minmax")
    with pytest.raises(InputError, match="policy must be one of"):
        plan_with_avoidance(sc, policy="nope")
    with pytest.raises(InputError, match="bound must be"):
        plan_with_avoidance(sc, bound="some")


def test_plan_with_avoidance_returns_a_writable_solution(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # The contract for `persimon solve`: (Solution, waiting); the file round-trips and the
    # guarantee recomputed from the loaded speeds matches the one recorded.
    from persimon.controllers import load_solution, write_solution

    sc = eight_and_circle()
    sol, waiting = plan_with_avoidance(sc)
    rec = sol.stats["avoidance"]
    assert rec["waiting_per_lap"] == waiting
    path = tmp_path / "sol.json"
    write_solution(sol, path)
    loaded = load_solution(path, sc)
    profiles = {r.name: r.profile for r in loaded.robots}
    g, _ = guaranteed_margin(sc, profiles)
    assert g == pytest.approx(rec["guaranteed_margin"], rel=1e-6)
    assert g > 0
    assert loaded.stability_margin == pytest.approx(sol.stability_margin)
    # also through the local LP (not the plain optimum): force it with a "any" bound plan
    sol2, _ = plan_with_avoidance(sc, bound="any")
    write_solution(sol2, tmp_path / "sol2.json")
    assert load_solution(tmp_path / "sol2.json", sc).stability_margin == pytest.approx(
        sol2.stability_margin)


def test_constant_speed_comparison_uses_its_own_worst_case_waiting() -> None:
    # The perpendicular crossings of _zone_sc, one point on a's bottom side (0, -20), covered
    # by a only over a 2 m chord (radius 1, straight side): τ = 2 s at 1 m/s, T = 80 m / 1.
    # At constant max speed a's own FCFS bound is two zones × (H = 1.6 + 0.5 hold incl. the
    # other's restart + own losses 0.5 + 0.5) = 6.2 s per lap (hand-derived above in
    # test_braking_and_restart_losses_hand_derived), so the comparison a user reads is
    # 2 / (80 + 6.2) − 0.01, NOT the margin of max speed with the plan's own waiting.
    from persimon.scenario import scenario_from_dict

    doc = {
        "points": {"xy": [[0.0, -20.0]], "production": 0.01},
        "robots": [
            {"name": "a", "path": {"waypoints": [[-10, 0], [10, 0], [10, -20], [-10, -20]]},
             "footprint": {"radius": 1.0}, "consumption": 1.0, "speed": {"min": 0.5, "max": 1.0}},
            {"name": "b", "path": {"waypoints": [[0, -5], [0, 5], [20, 5], [20, -5]]},
             "footprint": {"radius": 1.0}, "consumption": 1.0, "speed": {"min": 0.5, "max": 1.0}},
        ],
    }
    sol, _ = plan_with_avoidance(scenario_from_dict(doc))
    assert sol.constant_speed is not None
    assert sol.constant_speed.stability_margin == pytest.approx(2.0 / 86.2 - 0.01, rel=1e-9)
    assert list(sol.constant_speed.periods) == pytest.approx([80.0, 60.0])
    # The plan itself: one point, so it is the binding one; its margin beats flat out.
    assert list(sol.binding) == [0]
    assert sol.stability_margin > sol.constant_speed.stability_margin
