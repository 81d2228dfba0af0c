"""The Kalman variance field (theory §9) against independent oracles.

Oracles: scipy's ``solve_ivp`` (a general ODE integrator at tight tolerance, knowing nothing
of the Möbius closed form) on the same piecewise-constant information, and the hand-derived
periodic steady state of theory §9.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from persimon.motion import SpeedProfile, Trajectory
from persimon.sim import kalman_lap_peaks, riccati_step, simulate_kalman_arrays


class _Arcs:
    """Minimal CoverageArcs: point i covered on ``[start[k], end[k]]`` for its rows k."""

    def __init__(self, length: float, per_point: list[list[tuple[float, float]]]) -> None:
        self.length = length
        self.n_points = len(per_point)
        self.indptr = np.concatenate([[0], np.cumsum([len(a) for a in per_point])])
        self.start = np.array([a for arcs in per_point for a, _ in arcs], dtype=float)
        self.end = np.array([b for arcs in per_point for _, b in arcs], dtype=float)


# Hand derivation (theory §9): W = V = 1, T = 10, τ = 2 → P_lo² + 8 P_lo − (8 + h)/h = 0,
# h = tanh 2; P_lo = −4 + sqrt(16 + 8/h + 1).
_H = np.tanh(2.0)
_P_LO = -4.0 + np.sqrt(16.0 + 8.0 / _H + 1.0)
_P_HI = _P_LO + 8.0


def test_hand_derived_constants() -> None:
    lo, hi = _P_LO, _P_HI
    assert lo == pytest.approx(1.0297631918, abs=1e-10)
    assert hi == pytest.approx(9.0297631918, abs=1e-10)


def test_lap_peaks_hand_derived() -> None:
    peak, trough = kalman_lap_peaks([(np.array([0.0]), np.array([2.0]))], 10.0, 1.0, 1.0)
    assert peak[0] == pytest.approx(_P_HI, rel=1e-12)
    assert trough[0] == pytest.approx(_P_LO, rel=1e-12)


def test_long_run_converges_to_hand_derived_orbit_from_any_start() -> None:
    arcs = _Arcs(10.0, [[(3.0, 5.0)], [(3.0, 5.0)]])
    tr = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), start=0.0, duration=300.0)
    # Two very different initial variances; the orbit is attracting (theory §9).
    res = simulate_kalman_arrays([arcs], [tr], 300.0, process_noise=1.0, measurement_noise=1.0,
                                 initial_variance=np.array([0.0, 500.0]), samples=3001)
    last = res.times >= 200.0
    assert res.max_field[last].max() == pytest.approx(_P_HI, rel=1e-9)
    # Final time 300 = 30 laps: the robot is at s = 0, 5 s after the trough.
    np.testing.assert_allclose(res.final_field, _P_LO + 5.0, rtol=1e-9)


def _ivp(P0: float, W: float, pieces: list[tuple[float, float]]) -> float:
    """solve_ivp through consecutive (duration, information) stretches."""
    P = P0
    for dur, info in pieces:
        sol = solve_ivp(lambda _t, y, info=info: [W - info * y[0] ** 2], (0.0, dur), [P],
                        method="DOP853", rtol=1e-13, atol=1e-14)
        P = float(sol.y[0, -1])
    return P


@pytest.mark.parametrize(
    ("P0", "W", "pieces"),
    [
        (0.0, 1.0, [(3.0, 0.0), (2.0, 1.0), (5.0, 0.0), (2.0, 3.0)]),
        (50.0, 0.2, [(1.0, 0.5), (0.5, 4.0), (7.0, 0.0)]),
        (2.0, 0.0, [(1.0, 1.0), (2.0, 0.0), (3.0, 0.25)]),
        (1e-3, 5.0, [(0.01, 100.0), (10.0, 0.0), (0.3, 100.0)]),
    ],
)
def test_riccati_step_against_solve_ivp(
    P0: float, W: float, pieces: list[tuple[float, float]]
) -> None:
    P = P0
    for dur, info in pieces:
        P = float(riccati_step(P, W, info, dur))
    got = P
    assert got == pytest.approx(_ivp(P0, W, pieces), rel=1e-9)


def test_two_robots_information_adds_against_solve_ivp() -> None:
    # Loop of 12 m at 1 m/s (T = 12 s). Robot A covers [2, 6] with V = 2, robot B covers
    # [4, 8] with V = 0.5 on the same loop length: overlap [4, 6] has I = 1/2 + 2 = 2.5.
    arcs_a = _Arcs(12.0, [[(2.0, 6.0)]])
    arcs_b = _Arcs(12.0, [[(4.0, 8.0)]])
    prof = SpeedProfile.constant(12.0, 1.0)
    tra = Trajectory.from_profile(prof, start=0.0, duration=36.0)
    trb = Trajectory.from_profile(prof, start=0.0, duration=36.0)
    V = np.array([[2.0], [0.5]])
    res = simulate_kalman_arrays([arcs_a, arcs_b], [tra, trb], 36.0, process_noise=0.7,
                                 measurement_noise=V, initial_variance=3.0, samples=37)
    lap = [(2.0, 0.0), (2.0, 0.5), (2.0, 2.5), (2.0, 2.0), (4.0, 0.0)]
    expect = _ivp(3.0, 0.7, lap * 3)
    assert res.final_field[0] == pytest.approx(expect, rel=1e-9)
    # Samples every second are exact too: compare a few.
    for k in (5, 13, 30):
        pieces: list[tuple[float, float]] = []
        left = float(k)
        for dur, info in lap * 3:
            take = min(dur, left)
            if take > 0:
                pieces.append((take, info))
            left -= take
        assert res.max_field[k] == pytest.approx(_ivp(3.0, 0.7, pieces), rel=1e-9)


def test_peak_is_at_entry_and_never_negative() -> None:
    arcs = _Arcs(10.0, [[(1.0, 2.0), (6.0, 6.5)]])
    tr = Trajectory.from_profile(SpeedProfile([0.0, 5.0, 10.0], [0.5, 2.0]), start=0.0,
                                 duration=200.0)
    res = simulate_kalman_arrays([arcs], [tr], 200.0, process_noise=2.0, measurement_noise=0.3,
                                 initial_variance=0.0, samples=4001)
    assert np.all(res.max_field >= 0)
    assert res.peak_field >= res.max_field.max() - 1e-12
    # The steady state of the same lap (one robot, the window formula) bounds the late run.
    ent = np.array([float(tr.time_at(1.0)), float(tr.time_at(6.0))])
    ext = np.array([float(tr.time_at(2.0)), float(tr.time_at(6.5))])
    pk, _ = kalman_lap_peaks([(ent, ext)], float(tr.time_at(10.0)), 2.0, 1 / 0.3)
    late = res.times > 150
    assert res.max_field[late].max() <= pk[0] * (1 + 1e-9)
    assert res.peak_field == pytest.approx(pk[0], rel=1e-6)
