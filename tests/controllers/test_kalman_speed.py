"""Speed control for the Kalman variance field (theory §9) against hand-derived optima and
the exact simulator."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from persimon.controllers import solve_kalman
from persimon.controllers._basis import build_basis
from persimon.controllers._kalman import _Geometry, lap_peaks
from persimon.controllers._problem import ControlProblem
from persimon.errors import InfeasibleError, InputError
from persimon.scenario import scenario_from_dict
from persimon.sim import simulate


def _one_point(V: float, count: int = 16) -> dict:
    # A 4 m x 4 m square loop (L = 16 m); the point (2, 0) on the bottom side with a footprint
    # of radius 1 is covered exactly on s in [1, 3] (half-chord 1; the other sides are 2 m away).
    return {
        "points": {"xy": [[2.0, 0.0]], "production": 0.0},
        "robots": [{
            "name": "r", "path": {"waypoints": [[0, 0], [4, 0], [4, 4], [0, 4]]},
            "footprint": {"radius": 1.0}, "consumption": 1.0,
            "speed": {"min": 0.1, "max": 1.0}, "basis": {"kind": "rectangular", "count": count},
        }],
        "field": {"model": "kalman", "process_noise": 1.0, "measurement_noise": V},
    }


def test_one_point_optimum_is_hand_derived() -> None:
    # One arc of 2 m, 14 m of gap. The peak P_lo + W g falls as the gap g shrinks and as the
    # cover time c grows (the trough f_c(P) decreases in c for P > P*), so the optimum is v_max
    # off the arc (g = 14 s) and v_min on it (c = 20 s). With P* = √(WV), h = tanh(c √(W/V)):
    # P_lo = f_c(P_lo + W g)  ⇔  h P² + W g h P − P* W g − P*² h = 0.
    V, W, g, c = 100.0, 1.0, 14.0, 20.0
    Ps = np.sqrt(W * V)
    h = np.tanh(c * np.sqrt(W / V))
    qa, qb, qc = h, W * g * h, -(Ps * W * g + Ps**2 * h)
    p_lo = (-qb + np.sqrt(qb**2 - 4 * qa * qc)) / (2 * qa)
    expected = p_lo + W * g
    sol = solve_kalman(scenario_from_dict(_one_point(V)))
    assert sol.predicted_max_field == pytest.approx(expected, rel=1e-9)
    speed = sol.robots[0].profile.speed
    np.testing.assert_allclose(speed[1:3], 0.1, rtol=1e-9)  # on the arc: slowest
    np.testing.assert_allclose(np.delete(speed, [1, 2]), 1.0, rtol=1e-9)
    hist = sol.stats["peak_history"]
    assert all(b < a for a, b in itertools.pairwise(hist))  # never rises


def _hotspot() -> dict:
    # A circle of radius 2 through a process-noise hot spot at (2, 0), a poor sensor (V = 20).
    xs = np.arange(-2.5, 2.51, 0.5)
    xy = np.array([[x, y] for y in xs for x in xs])
    W = 0.01 + 2.0 * np.exp(-((xy[:, 0] - 2) ** 2 + xy[:, 1] ** 2) / (2 * 0.5**2))
    return {
        "points": {"xy": xy.tolist(), "production": {"base": 0.01, "bumps": [
            {"center": [2.0, 0.0], "sigma": 0.6, "amplitude": 0.2}]}},
        "robots": [{
            "name": "r1", "path": {"circle": {"center": [0, 0], "radius": 2.0}},
            "footprint": {"radius": 2.1}, "consumption": 1.0,
            "speed": {"min": 0.1, "max": 1.0}, "basis": {"kind": "rectangular", "count": 30},
        }],
        "field": {"model": "kalman", "process_noise": W.tolist(), "measurement_noise": 20.0},
    }


def test_hotspot_beats_both_baselines_and_matches_the_exact_simulation() -> None:
    sc = scenario_from_dict(_hotspot())
    sol = solve_kalman(sc)
    starts = sol.stats["start_peaks"]
    assert sol.predicted_max_field < starts["constant_max_speed"] * (1 - 1e-3)
    assert sol.predicted_max_field < starts["linear_margin_controller"]
    assert sol.constant_speed is not None
    assert sol.constant_speed.predicted_max_field == pytest.approx(starts["constant_max_speed"])
    # From zero variance the Möbius lap maps are increasing, so the run approaches the
    # periodic orbit from below: the run's exact peak tends to the certified peak.
    T = sol.robots[0].period
    res = simulate(sc, sol, 80 * T, initial_field=0.0, samples=50)
    assert res.metadata["field"] == "kalman"
    assert res.peak_field <= sol.predicted_max_field * (1 + 1e-12)
    assert res.peak_field == pytest.approx(sol.predicted_max_field, rel=1e-7)


def test_complex_step_gradient_matches_central_differences() -> None:
    sc = scenario_from_dict(_hotspot())
    pr = ControlProblem.from_scenario(sc)
    b = build_basis(pr.robots[0])
    fm = sc.field_model
    W = np.asarray(fm.process_noise)
    info = 1 / np.asarray(fm.measurement_noise)
    geo = _Geometry(pr, b, W, info)
    a = 1 / np.linspace(0.3, 0.9, b.size)
    pk, J = geo.peaks(a, grad=True)
    # the SLP's lap map equals the simulator's periodic computation (independent code)
    np.testing.assert_allclose(pk, lap_peaks(pr, b.render(a), W, info), rtol=1e-12)
    for j in (0, 7, 21):
        h = 1e-6 * a[j]
        up, dn = a.copy(), a.copy()
        up[j] += h
        dn[j] -= h
        fd = (geo.peaks(up)[0] - geo.peaks(dn)[0]) / (2 * h)
        np.testing.assert_allclose(J.toarray()[:, j], fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())


def test_errors() -> None:
    doc = _one_point(1.0)
    doc["points"]["xy"].append([2.0, 2.0])  # the square's centre: 2 m from every side
    with pytest.raises(InfeasibleError, match=r"points\[1\] \(2, 2\) is never covered"):
        solve_kalman(scenario_from_dict(doc))
    lin = _one_point(1.0)
    del lin["field"]
    with pytest.raises(InputError, match=r"field\.model: kalman"):
        solve_kalman(scenario_from_dict(lin))
