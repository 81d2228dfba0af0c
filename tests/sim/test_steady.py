"""Steady state without simulating, checked against long simulations and the minmax LP."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.motion import SpeedProfile, Trajectory
from persimon.sim import multi_robot_peak_bound, simulate_arrays, steady_state_peak

from ._cases import arcs


def _random_single(seed: int) -> tuple:
    rng = np.random.default_rng(seed)
    L = 10.0
    per_point = []
    for _ in range(40):
        m = int(rng.integers(1, 4))
        cuts = np.sort(rng.uniform(0, L, 2 * m))
        per_point.append([(float(cuts[2 * k]), float(cuts[2 * k + 1])) for k in range(m)])
    a = arcs(L, per_point)
    prof = SpeedProfile(np.linspace(0, L, 6), rng.uniform(0.5, 2.0, 5))
    p = rng.uniform(0.05, 0.2, 40)
    c = rng.uniform(1.0, 3.0, 40)
    return a, prof, c, p


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_window_formula_matches_a_long_simulation(seed: int) -> None:
    a, prof, c, p = _random_single(seed)
    ss = steady_state_peak(a, prof, c, p, start=1.3, initial_field=np.full(40, 3.0))
    T = prof.period
    dur = 400 * T
    tr = Trajectory.from_profile(prof, 1.3, dur)
    # Peak over the last 20 laps only: by then every stable point is on its orbit.
    head = simulate_arrays([a], c[None], p, [tr.split_at(380 * T)[0]], 380 * T,
                           initial_field=3.0)
    tail = simulate_arrays([a], c[None], p, [tr.split_at(380 * T)[1]], 20 * T,
                           initial_field=head.final_field)
    st_ = ss.stable
    assert st_.any()
    np.testing.assert_allclose(tail.peak_per_point[st_], ss.peak[st_], rtol=1e-9, atol=1e-12)
    assert np.all(np.isinf(ss.peak[~st_]))
    # windows never exceed the single-arc bound p (T - tau)
    tau = np.asarray(a.tau(prof))
    assert np.all(ss.peak[st_] <= p[st_] * (T - tau[st_]) + 1e-12)
    # time to steady state: after it the run equals the periodic orbit
    fast = st_ & (ss.time_to_steady < 380 * T)
    probe = np.linspace(0, 380 * T, 4001)
    run = simulate_arrays([a], c[None], p, [tr], 380 * T, initial_field=3.0,
                          snapshot_times=probe)
    orbit0 = ss.field_at_start
    pre = simulate_arrays([a], c[None], p, [Trajectory.from_profile(prof, 1.3, 381 * T,
                                                                  t0=-T)],
                          381 * T, t_start=-T, snapshot_times=probe)
    assert np.allclose(pre.snapshots[0][st_], orbit0[st_], atol=1e-9)
    for i in np.flatnonzero(fast)[:10]:
        after = probe > ss.time_to_steady[i] + 1e-9
        before = probe < ss.time_to_steady[i] - T  # at least a lap before: not yet merged
        np.testing.assert_allclose(run.snapshots[after, i], pre.snapshots[after, i],
                                   atol=1e-9)
        if before.any():
            assert np.any(np.abs(run.snapshots[before, i] - pre.snapshots[before, i]) > 1e-9)


def test_time_to_steady_from_a_high_field_hand_derived() -> None:
    # One arc [2, 3] on 10 m at 1 m/s, p = 1, c = 20, start 0, Z0 = 100: every lap the
    # arc removes 19 (net) and the gap adds 9 -> -10 per lap until it empties. At the entry
    # of lap k (t = 2 + 10k) Z = 102 - 10k; the arc empties it when 102 - 10k <= 19, k = 9:
    # Z(92) = 12, zero at 92 + 12/19.
    a = arcs(10.0, [[(2.0, 3.0)]])
    ss = steady_state_peak(a, SpeedProfile.constant(10.0, 1.0), 20.0, 1.0,
                           initial_field=100.0)
    assert ss.time_to_steady.tolist() == pytest.approx([92 + 12 / 19])
    assert ss.field_at_start.tolist() == pytest.approx([7.0])  # 7 s after leaving s = 3


def test_multi_robot_bound_holds_on_long_runs() -> None:
    rng = np.random.default_rng(5)
    A = arcs(10.0, [[(float(x), float(x) + 1.0)] for x in rng.uniform(0, 10, 20)])
    B = arcs(7.0, [[(float(x), float(x) + 1.0)] for x in rng.uniform(0, 7, 20)])
    pa, pb = SpeedProfile.constant(10.0, 1.0), SpeedProfile([0, 2, 7], [0.7, 1.3])
    c = np.array([np.full(20, 5.0), np.full(20, 5.0)])
    p = np.full(20, 0.9)
    bound = multi_robot_peak_bound([A, B], [pa, pb], c, p)
    # each robot alone is unstable (c tau / T = 0.5 and about 0.67 < 0.9), together stable
    assert np.all(np.isfinite(bound))
    dur = 3000.0
    r = simulate_arrays(
        [A, B], c, p,
        [Trajectory.from_profile(pa, 0.0, dur), Trajectory.from_profile(pb, 3.0, dur)], dur,
    )
    assert np.all(r.peak_per_point <= bound + 1e-9)
    # hand check of the bound's definition for one point, brute force on a fine grid of w
    T = np.array([pa.period, pb.period])
    tau = np.array([np.asarray(A.tau(pa))[0], np.asarray(B.tau(pb))[0]])
    w = np.linspace(0, 2000, 2_000_001)
    f = p[0] * w - (c[:, 0] * tau) @ np.floor(w[None, :] / T[:, None])
    assert bound[0] == pytest.approx(f.max(), abs=p[0] * 1e-3 * 1.01)
    assert bound[0] >= f.max() - 1e-12


def test_unstable_and_idle_points() -> None:
    a = arcs(10.0, [[(2.0, 3.0)], [], [(0.0, 10.0)]])
    ss = steady_state_peak(a, SpeedProfile.constant(10.0, 1.0), [5.0, 1.0, 1.0], [1.0, 0.0, 0.5],
                           initial_field=[0.0, 2.0, 0.0])
    # point 0: c tau = 5 < p T = 10; point 1: never covered, p = 0; point 2: always covered
    assert ss.stable.tolist() == [False, False, True]
    assert ss.peak.tolist() == [np.inf, 0.0, 0.0]
    assert ss.time_to_steady.tolist() == [np.inf, np.inf, 0.0]


def test_agrees_with_the_minmax_lp_prediction() -> None:
    controllers = pytest.importorskip("persimon.controllers")
    scenario = pytest.importorskip("persimon.scenario")
    sc = scenario.scenario_from_dict({
        "points": {"xy": [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [2, 0.6]],
                   "production": 0.1},
        "robots": [{
            "name": "r1",
            "path": {"waypoints": [[-1, -0.5], [5, -0.5], [5, 0.5], [-1, 0.5]]},
            "footprint": {"radius": 0.8}, "consumption": 2.0,
            "speed": {"min": 0.1, "max": 1.0}, "basis": {"kind": "aligned"},
        }],
    })
    sol = controllers.solve(sc, "minmax", min_margin=0.01)
    assert sol.status.value == "optimal"
    prof = sol.robots[0].profile
    (a,) = sc.coverage()
    c = np.asarray(sc.robots[0].consumption)
    p = np.asarray(sc.points.production)
    ss = steady_state_peak(a, prof, c, p)
    assert ss.peak_field == pytest.approx(sol.predicted_max_field, rel=1e-6)
    T = prof.period
    tr = Trajectory.from_profile(prof, 0.0, 300 * T)
    head, tail = tr.split_at(280 * T)
    z = simulate_arrays([a], c[None], p, [head], 280 * T).final_field
    r = simulate_arrays([a], c[None], p, [tail], 20 * T, initial_field=z)
    assert r.peak_field == pytest.approx(sol.predicted_max_field, rel=1e-6)
