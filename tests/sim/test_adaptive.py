"""Online estimation of the production rate with re-planning (theory §10)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from persimon.controllers import ControlProblem, Status, point_slack, solve
from persimon.motion import Trajectory
from persimon.scenario import scenario_from_dict
from persimon.sim import (
    Observations,
    ProductionEstimator,
    observe_linear,
    simulate,
    simulate_adaptive,
)
from persimon.sim._adaptive import observe_run

# A circle of radius 2 through a production hot spot; every grid point except the centre has
# an uncovered gap in each lap (the centre, 2 m from the whole path, is always covered).
XS = np.arange(-2.5, 2.51, 0.5)
XY = [[float(x), float(y)] for y in XS for x in XS]


def _doc(amplitude: float = 0.2, vmin: float = 0.1) -> dict:
    return {
        "points": {"xy": XY, "production": {"base": 0.01, "bumps": [
            {"center": [2.0, 0.0], "sigma": 0.6, "amplitude": amplitude}]}},
        "robots": [{"name": "r1", "path": {"circle": {"center": [0, 0], "radius": 2.0}},
                    "footprint": {"radius": 2.1}, "consumption": 1.0,
                    "speed": {"min": vmin, "max": 1.0},
                    "basis": {"kind": "rectangular", "count": 30}}],
    }


def _gap_points(sc) -> np.ndarray:
    a = sc.coverage()[0]
    ip = np.asarray(a.indptr)
    covered = np.bincount(np.repeat(np.arange(sc.n_points), np.diff(ip)),
                          weights=np.asarray(a.end) - np.asarray(a.start), minlength=sc.n_points)
    return np.flatnonzero(covered < a.length - 1e-9)


def test_observing_integrator_equals_simulate() -> None:
    # The observer's own event loop and the library's Lindley scan are independent codes.
    sc = scenario_from_dict(_doc())
    sol = solve(sc)
    tr = Trajectory.from_profile(sol.profiles[0], start=0.3, duration=500.0)
    c = np.stack([r.consumption for r in sc.robots])
    z0 = np.linspace(0, 3, sc.n_points)
    Z, peak, _, _ = observe_linear(sc.coverage(), c, sc.points.production, [tr], 0.0, 500.0, z0)
    res = simulate(sc, {"r1": tr}, 500.0, initial_field=z0)
    np.testing.assert_allclose(Z, res.final_field, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(peak, res.peak_per_point, rtol=1e-12, atol=1e-12)
    # The samples the adaptive run takes from the same single integration.
    ts = np.linspace(0.0, 500.0, 37)
    run = simulate(sc, {"r1": tr}, 500.0, initial_field=z0, samples=37)
    *_, smax, n_ev = observe_run(sc.coverage(), c, sc.points.production, [tr], 0.0, 500.0, z0,
                                 samples=ts)
    np.testing.assert_allclose(run.times, ts, rtol=0, atol=1e-12)
    np.testing.assert_allclose(smax, run.max_field, rtol=1e-12, atol=1e-12)
    assert n_ev == run.n_coverage_events


def test_verified_adaptive_run_agrees_with_the_simulator_segment_by_segment() -> None:
    # verify=True integrates every segment a second time with the simulator and raises on any
    # difference above 1e-9; the single-integration run must give the same record.
    sc = scenario_from_dict(_doc())
    p = sc.points.production
    one = simulate_adaptive(sc, 0.8 * p, 4 * 80.0, replan_every=1.0)
    two = simulate_adaptive(sc, 0.8 * p, 4 * 80.0, replan_every=1.0, verify=True)
    np.testing.assert_array_equal(one.max_field, two.max_field)
    assert one.peak_field == two.peak_field


def test_noise_free_estimate_is_exact_after_one_observed_lap() -> None:
    sc = scenario_from_dict(_doc())
    p = sc.points.production
    res = simulate_adaptive(sc, 0.8 * p, 3 * 80.0, replan_every=1.0)
    md = res.metadata["adaptive"]
    est = np.asarray(md["estimates"])
    gap = _gap_points(sc)
    assert gap.size == sc.n_points - 1
    # Segment 1 (first lap) sees each departure; its next arrival is in lap 2.
    np.testing.assert_allclose(est[2][gap], p[gap], rtol=1e-9)
    never = np.setdiff1d(np.arange(sc.n_points), gap)
    np.testing.assert_array_equal(est[2][never], 0.8 * p[never])  # unobservable: prior kept


def test_noisy_error_falls_like_one_over_sqrt_laps() -> None:
    sc = scenario_from_dict(_doc())
    p = sc.points.production
    gap = _gap_points(sc)
    laps = np.array([4, 16, 64])
    errs = []
    for n in laps:
        trial = []
        for seed in range(3):
            res = simulate_adaptive(sc, p, 1e9, replan_every=1.0, noise=0.05, seed=seed,
                                    max_segments=int(n))
            est = np.asarray(res.metadata["adaptive"]["estimates"][-1])
            trial.append(np.sqrt(np.mean((est[gap] - p[gap]) ** 2)))
        errs.append(np.mean(trial))
    slope = np.polyfit(np.log(laps), np.log(errs), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.15)


def test_adaptive_stays_bounded_where_the_fixed_controller_diverges() -> None:
    # True production 1.25x the prior; find the hot-spot amplitude where the prior's margin
    # controller is unstable under the truth (negative true margin) but a stable one exists.
    prior_doc = _doc(amplitude=0.6, vmin=0.05)
    sc = scenario_from_dict(prior_doc)
    prior = sc.points.production
    truth = 1.25 * prior
    sol = solve(sc)
    assert sol.status is Status.OPTIMAL
    base = ControlProblem.from_scenario(sc)
    fixed_true = point_slack(dataclasses.replace(base, production=truth), list(sol.profiles))
    assert fixed_true.min() < 0  # the fixed controller diverges under the truth
    best_true = solve(dataclasses.replace(base, production=truth))
    assert best_true.stability_margin > 0  # but a stabilising controller exists
    T = sol.robots[0].period
    n_laps = 40
    duration = n_laps * T
    fixed = simulate(sc, sol, duration, true_production=truth, samples=4000)
    adaptive = simulate_adaptive(sc, prior, duration, true_production=truth, replan_every=1.0)

    def window_peak(res, lo: float, hi: float) -> float:
        m = (res.times >= lo) & (res.times <= hi)
        return float(res.max_field[m].max())

    t_end = adaptive.times[-1]
    laps = adaptive.metadata["adaptive"]["replans"][-1]["periods"][0]
    last10 = window_peak(adaptive, t_end - 10 * laps, t_end)
    before = window_peak(adaptive, t_end - 20 * laps, t_end - 10 * laps)
    assert last10 <= 1.01 * before
    # The fixed controller's peak grows linearly: the last quarter well above the first.
    q = duration / 4
    assert window_peak(fixed, 3 * q, duration) > 1.5 * window_peak(fixed, q, 2 * q)
    assert adaptive.metadata["adaptive"]["replans"][-1]["margin_true"] > 0


def test_estimator_basis_nnls_recovers_weights() -> None:
    # p = Φ θ with two Gaussian bumps; noise-free observations recover θ by NNLS.
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 4, (60, 2))
    centres = np.array([[1.0, 1.0], [3.0, 3.0]])
    Phi = np.exp(-((xy[:, None, :] - centres[None]) ** 2).sum(-1) / 2)
    theta = np.array([0.3, 0.05])
    p = Phi @ theta
    est = ProductionEstimator(np.zeros(60), Phi, forgetting=0.9)
    gaps = rng.uniform(1, 5, 60)
    zero = np.zeros(60, np.intp)
    est.update(Observations(np.arange(60), np.zeros(60), gaps, p * gaps, zero, zero))
    np.testing.assert_allclose(est.estimate(), p, rtol=1e-7)


def _two_robot_doc() -> dict:
    # Two circles of radius 2 whose footprints overlap around x = 1.5; grid points kept where
    # some footprint reaches them. A hot spot sits where only robot a serves.
    xs = np.arange(-3.0, 6.01, 0.5)
    ys = np.arange(-3.0, 3.01, 0.5)
    pts = []
    for y in ys:
        for x in xs:
            da = abs(np.hypot(x, y) - 2.0)
            db = abs(np.hypot(x - 3.0, y) - 2.0)
            if min(da, db) <= 1.0:
                pts.append([float(x), float(y)])
    robot = {"footprint": {"radius": 1.2}, "consumption": 1.0,
             "speed": {"min": 0.05, "max": 1.0}, "basis": {"kind": "rectangular", "count": 24}}
    return {
        "points": {"xy": pts, "production": {"base": 0.01, "bumps": [
            {"center": [-2.0, 0.0], "sigma": 0.5, "amplitude": 0.6}]}},
        "robots": [
            {"name": "a", "path": {"circle": {"center": [0, 0], "radius": 2.0}}, **robot},
            {"name": "b", "path": {"circle": {"center": [3, 0], "radius": 2.0}}, **robot},
        ],
    }


def test_distributed_estimates_only_from_own_observations_and_stays_stable() -> None:
    sc = scenario_from_dict(_two_robot_doc())
    p = sc.points.production
    truth = 1.25 * p
    res = simulate_adaptive(sc, p, 1e9, true_production=truth, replan_every=1.0,
                            distributed=True, max_segments=12)
    md = res.metadata["adaptive"]
    assert md["distributed"]
    est = np.asarray(md["estimates"][-1])  # (R, N): each robot's own estimate
    assert est.shape == (2, sc.n_points)
    ip = [np.diff(np.asarray(a.indptr)) > 0 for a in sc.coverage()]
    only = [ip[0] & ~ip[1], ip[1] & ~ip[0]]
    for r in (0, 1):
        # A point only robot r serves (and that has a gap) is learnt exactly by r alone ...
        gap = np.intersect1d(np.flatnonzero(only[r]), _gap_points_robot(sc, r))
        assert gap.size > 10
        np.testing.assert_allclose(est[r][gap], truth[gap], rtol=1e-9)
        # ... while the other robot, which never sees it, keeps its prior there.
        np.testing.assert_array_equal(est[1 - r][gap], p[gap])
    # The shared initial plan is unstable under the truth; robot a's own re-plan fixes it.
    assert md["replans"][0]["margin_true"] < 0
    assert md["replans"][-1]["margin_true"] > 0


def _gap_points_robot(sc, r: int) -> np.ndarray:
    a = sc.coverage()[r]
    ip = np.asarray(a.indptr)
    covered = np.bincount(np.repeat(np.arange(sc.n_points), np.diff(ip)),
                          weights=np.asarray(a.end) - np.asarray(a.start), minlength=sc.n_points)
    return np.flatnonzero((covered > 0) & (covered < a.length - 1e-9))


def test_warm_replanner_matches_cold_and_the_library() -> None:
    # The warm model changes only the point rows' bounds; cold rebuilds the same LP; the
    # library's solve(then="none") is an independent build (its own scaling, dedupe, rows).
    # The optimum B is unique, so all three agree to the solver tolerance: HiGHS's 1e-7 on
    # rows of order one, times (1 + κ) ≤ 10 here, times the row scale (theory §11).
    from persimon.sim._adaptive_lp import MarginReplanner

    sc = scenario_from_dict(_doc())
    base = ControlProblem.from_scenario(sc)
    p = base.production
    rng = np.random.default_rng(1)
    ests = [p * rng.uniform(0.8, 1.2, p.size) for _ in range(6)]
    warm, cold = MarginReplanner(base), MarginReplanner(base, warm=False)
    tol = 1e-6 * max(warm.scale, float(p.max()))
    for q in ests:
        sw, bw, prw = warm.solve(q)
        sc_, bc, _ = cold.solve(q)
        lib = solve(dataclasses.replace(base, production=q), "margin", then="none")
        assert sw == sc_ == "optimal"
        assert bw == pytest.approx(bc, abs=tol)
        assert bw == pytest.approx(lib.stability_margin, abs=tol)
        # the margin is recomputed from the speeds returned (theory §2)
        assert prw is not None
        slack = point_slack(dataclasses.replace(base, production=q), prw)
        assert bw == pytest.approx(float(slack.min()), abs=1e-12)
    # After the first solve the warm basis is reused: far fewer simplex iterations.
    assert sum(warm.iterations[1:]) < 0.5 * sum(cold.iterations[1:])


def test_warm_started_adaptive_run_learns_and_records_replans() -> None:
    sc = scenario_from_dict(_doc())
    p = sc.points.production
    res = simulate_adaptive(sc, 0.8 * p, 3 * 80.0, replan_every=1.0, warm_start=True)
    md = res.metadata["adaptive"]
    assert md["warm_start"] is True
    est = np.asarray(md["estimates"])
    gap = _gap_points(sc)
    np.testing.assert_allclose(est[2][gap], p[gap], rtol=1e-9)
    later = md["replans"][1:]
    assert later
    assert all(r["status"] == "optimal" and r["lp_iterations"] for r in later)
    # The controller planned for the exact estimate has the true margin it was planned with
    # at every learnt point (the centre keeps 0.8 p, so the true margin can only be lower).
    assert later[-1]["margin_true"] <= later[-1]["margin_estimated"] + 1e-9
    assert later[-1]["margin_true"] > 0
