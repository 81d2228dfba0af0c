"""Kalman variance control for several robots on a synchronised schedule (theory §9, §12):
hand-derived periodic steady states, the exact simulator, and the linear field's plans."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from persimon.controllers import Status, solve_kalman, with_solution_starts
from persimon.controllers._basis import build_basis
from persimon.controllers._kalman_sync import (
    _Events,
    certify_kalman_plan,
    solve_kalman_synchronised,
)
from persimon.controllers._sync_lp import Layout, Plan, plan_vector
from persimon.errors import InfeasibleError
from persimon.scenario import scenario_from_dict
from persimon.sim import kalman_lap_peaks, simulate

from ._helpers import arcs, problem, robot


def _ring_pair(vmin: float) -> object:
    # Ring L = 20 m, one point covered on [3, 5] (ℓ = 2 m) by both robots, v in [vmin, 1].
    a = arcs(20.0, [[(3.0, 5.0)]])
    return problem(0.2, [robot("a", a, 2.0, vmin, 1.0, basis="aligned"),
                         robot("b", a, 2.0, vmin, 1.0, basis="aligned", index=1)])


def _steady_peak(g: float, tau: float) -> float:
    # W = V = 1 (P* = 1, k = 1): a gap g then a cover τ per cycle. P_hi = P_lo + g and
    # P_lo = (P_hi + h)/(1 + P_hi h), h = tanh τ, so P_lo² + g P_lo − (g + h)/h = 0.
    h = np.tanh(tau)
    p_lo = (-g + np.sqrt(g * g + 4.0 * (g + h) / h)) / 2.0
    return float(p_lo + g)


def test_two_robots_half_a_period_apart_are_one_robot_at_twice_the_rate() -> None:
    # Both at 1 m/s (T = 20 s), phases 0 and 10 s: the point is covered 2 s every 10 s, the
    # §9 example (W, V, T, τ) = (1, 1, 10, 2) whose peak is 9.0297631918 (theory §9).
    pb = _ring_pair(0.5)
    bases = tuple(build_basis(r) for r in pb.robots)
    lay = Layout.of(bases, (1, 1))
    plan = Plan(tuple(np.ones(b.size) for b in bases), np.array([0.0, 10.0]), 20.0)
    _, starts, peak = certify_kalman_plan(pb, lay, plan, np.ones(1), np.ones(1))
    assert peak[0] == pytest.approx(9.0297631918, abs=1e-9)
    assert peak[0] == pytest.approx(_steady_peak(8.0, 2.0), rel=1e-12)
    one, _ = kalman_lap_peaks([(np.array([3.0]), np.array([5.0]))], 10.0, 1.0, 1.0)
    assert peak[0] == pytest.approx(float(one[0]), rel=1e-12)
    # θ_b = 10 s: b passes s = 0 at t = 10 s, so at t = 0 it is 10 m behind: s = 10 m.
    np.testing.assert_allclose(starts, [0.0, 10.0], atol=1e-12)
    # The SLP's own lap map (another code path) agrees.
    ev = _Events(pb, lay, np.ones(1))
    pk, _ = ev.peaks(plan_vector(lay, plan), np.ones(1))
    assert pk[0] == pytest.approx(peak[0], rel=1e-12)


def test_two_robot_ring_optimum_is_hand_derived() -> None:
    # v in [0.5, 1]: each robot spends d_r ≤ 4 s on the arc and ≥ 18 s off it. A longer
    # cover lowers the trough (f_τ decreases in τ above P*) and, with the period fixed by
    # the off-arc time, shortens the gaps; the two gaps sum to T − d_a − d_b, and the peak is
    # the larger of the two gap ends, smallest for equal gaps. So the optimum is v_min on
    # the arc, v_max off it (T = 22 s), half a period apart: gaps of 7 s, covers of 4 s.
    sol = solve_kalman_synchronised(_ring_pair(0.5), 1.0, 1.0, seeds=1)
    assert sol.status is Status.OPTIMAL, sol.message
    assert sol.schedule == "synchronised"
    assert sol.predicted_max_field == pytest.approx(_steady_peak(7.0, 4.0), rel=1e-9)
    assert sol.period == pytest.approx(22.0, rel=1e-9)
    a, b = sol.robots
    # Half a period apart: b passes a's start 11 s later.
    dt = (float(a.profile.time_to(np.array([b.start]))[0]) - 0.0) % 22.0
    assert min(dt, 22.0 - dt) == pytest.approx(11.0, abs=1e-6)


def _crossing_circles(count: int = 12) -> dict:
    # Two circles of radius 2 centred at (∓1, 0), crossing at (0, ±√3): two zones. A process
    # noise hot spot at (2, 0) on the right circle, a poor sensor (V = 20). Grid points within
    # 1.4 m of a path (the footprint radius is 1.5 m), so every point is covered.
    xs = np.arange(-3.5, 3.51, 1.0)
    xy = np.array([[x, y] for y in xs for x in xs])
    d = np.minimum(np.abs(np.hypot(xy[:, 0] + 1, xy[:, 1]) - 2),
                   np.abs(np.hypot(xy[:, 0] - 1, xy[:, 1]) - 2))
    xy = xy[d < 1.4]
    W = 0.01 + 2.0 * np.exp(-((xy[:, 0] - 2) ** 2 + xy[:, 1] ** 2) / (2 * 0.5**2))
    return {
        "points": {"xy": xy.tolist(), "production": {"base": 0.01, "bumps": [
            {"center": [2.0, 0.0], "sigma": 0.6, "amplitude": 0.2}]}},
        "robots": [{
            "name": f"r{k}", "path": {"circle": {"center": [c, 0], "radius": 2.0}},
            "footprint": {"radius": 1.5}, "consumption": 1.0, "laps_per_period": 1,
            "speed": {"min": 0.1, "max": 1.0}, "basis": {"kind": "rectangular", "count": count}}
            for k, c in enumerate((-1.0, 1.0))],
        "field": {"model": "kalman", "process_noise": W.tolist(), "measurement_noise": 20.0},
    }


def test_crossing_circles_beat_the_linear_plans_and_match_the_exact_simulation() -> None:
    sc = scenario_from_dict(_crossing_circles())
    sol = solve_kalman(sc)
    assert sol.status is Status.OPTIMAL, sol.message
    assert sol.schedule == "synchronised"
    starts = sol.stats["start_peaks"]
    # Better than the linear field's synchronised minmax plan evaluated on the Kalman field.
    assert sol.predicted_max_field < starts["linear_minmax_controller"] * (1 - 1e-2)
    assert all(b < a for a, b in itertools.pairwise(sol.stats["peak_history"]))
    assert sol.stats["zones"] == 2
    assert all(v == 0.0 for v in sol.stats["supervised_stop_seconds"].values())
    # From zero variance the lap maps are increasing: the exact run tends to the certified
    # periodic peak from below.
    T = sol.period
    assert T is not None
    res = simulate(with_solution_starts(sc, sol), sol, 60 * T, initial_field=0.0, samples=20)
    assert res.peak_field <= sol.predicted_max_field * (1 + 1e-12)
    assert res.peak_field == pytest.approx(sol.predicted_max_field, rel=1e-7)


def test_gradient_matches_central_differences() -> None:
    sc = scenario_from_dict(_crossing_circles(8))
    from persimon.controllers._problem import ControlProblem

    pb = ControlProblem.from_scenario(sc)
    bases = tuple(build_basis(r) for r in pb.robots)
    lay = Layout.of(bases, (1, 1))
    W = np.asarray(sc.field_model.process_noise)
    info = 1 / np.asarray(sc.field_model.measurement_noise)
    ev = _Events(pb, lay, W)
    rng = np.random.default_rng(3)
    alphas = tuple(1 / rng.uniform(0.3, 0.9, b.size) for b in bases)
    T = float(bases[0].Lambda @ alphas[0])
    alphas = (alphas[0], alphas[1] * T / float(bases[1].Lambda @ alphas[1]))
    x = plan_vector(lay, Plan(alphas, np.array([0.0, 0.37 * T]), T))
    _, J = ev.peaks(x, info, grad=True)
    assert J is not None
    for j in (0, 5, 11, lay.theta + 1, lay.t_col):
        h = 1e-6 * max(abs(x[j]), 1.0)
        up, dn = x.copy(), x.copy()
        up[j] += h
        dn[j] -= h
        fd = (ev.peaks(up, info)[0] - ev.peaks(dn, info)[0]) / (2 * h)
        np.testing.assert_allclose(J.toarray()[:, j], fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())


def test_a_point_no_robot_covers_is_infeasible() -> None:
    pb = problem([0.2, 0.2], [
        robot("a", arcs(20.0, [[(3.0, 5.0)], []]), 2.0, 0.5, 1.0, basis="aligned"),
        robot("b", arcs(20.0, [[(3.0, 5.0)], []]), 2.0, 0.5, 1.0, basis="aligned", index=1)])
    with pytest.raises(InfeasibleError, match=r"never covered by any robot"):
        solve_kalman_synchronised(pb, 1.0, 1.0, seeds=1)
