"""Drivable profiles and constant-acceleration trajectories (hand-derived oracles)."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.errors import InputError
from persimon.motion import DrivableProfile, SpeedProfile, Trajectory

# Two cells: 4 m at 1 m/s, 4 m at 2 m/s, a = d = 1 m/s^2. v² rises 1 -> 4 at 2 a = 2 per m,
# so the accelerating ramp is 1.5 m long (4.0 .. 5.5) and takes (2 - 1) / 1 = 1 s; the
# braking ramp 6.5 .. 8.0 likewise; the cruise 1 m at 2 m/s takes 0.5 s: T = 4 + 1 + 0.5 + 1.
STEP = SpeedProfile([0.0, 4.0, 8.0], [1.0, 2.0])


def _knot_errors(tr: Trajectory) -> tuple[float, float]:
    dt = np.diff(tr.t)
    pos = tr.s[:-1] + tr.v[:-1] * dt + 0.5 * tr.a[:-1] * dt**2 - tr.s[1:]
    vel = tr.v[1:] - (tr.v[:-1] + tr.a[:-1] * dt)
    return float(np.max(np.abs(pos))), float(np.max(np.abs(vel)))


def test_two_cell_ramps_hand_derived() -> None:
    d = DrivableProfile(STEP, max_accel=1.0, max_decel=1.0)
    np.testing.assert_allclose(d.knots, [0.0, 4.0, 5.5, 6.5, 8.0], atol=1e-12)
    np.testing.assert_allclose(d.accel, [0.0, 1.0, 0.0, -1.0], atol=1e-12)
    assert d.period == pytest.approx(6.5, abs=1e-12)
    # time_to(5.0): 4 s + ramp: 1 m from v=1 with a=1: v(5)=sqrt(3), t = (sqrt3 - 1) / 1
    assert float(d.time_to(5.0)) == pytest.approx(4.0 + np.sqrt(3.0) - 1.0, abs=1e-12)
    assert float(d.time_to(8.0 + 5.0)) == pytest.approx(6.5 + 3.0 + np.sqrt(3.0), abs=1e-12)
    assert float(d.position_after(np.sqrt(3.0) - 1.0, start=4.0)) == pytest.approx(5.0)


def test_short_cell_never_reaches_its_speed() -> None:
    # Middle cell 1 m at 3 m/s between 1 m/s cells, a = d = 1: v² rises 1 + 2x and falls
    # symmetrically, meeting at x = 0.5 with v² = 2 < 9.
    p = SpeedProfile([0.0, 4.0, 5.0, 9.0], [1.0, 3.0, 1.0])
    d = DrivableProfile(p, max_accel=1.0, max_decel=1.0)
    assert float(np.max(d.speed_at(np.linspace(0, 9, 9001)))) == pytest.approx(np.sqrt(2.0))
    # 0.5 m ramp from 1 to sqrt2 at a = 1: (sqrt2 - 1) s each way
    assert d.period == pytest.approx(8.0 + 2.0 * (np.sqrt(2.0) - 1.0), abs=1e-12)


def test_envelope_is_periodic_across_zero() -> None:
    # The slow cell is the first: braking happens at the END of the loop (before s = L).
    p = SpeedProfile([0.0, 1.0, 9.0], [0.5, 2.0])
    d = DrivableProfile(p, max_accel=0.5, max_decel=0.25)
    # v² from 4 down to 0.25 at 2 d = 0.5 per m: 7.5 m... limited by the cell, 8 m long,
    # acceleration ramp from 0.25 to 4 at 1 per m: 3.75 m; they meet where
    # 0.25 + x = 0.25 + 0.5 (8 - x) -> x = 8/3, v² = 0.25 + 8/3
    assert float(d.speed_at(9.0 - 1e-9)) == pytest.approx(0.5, abs=1e-6)
    assert float(d.speed_at(1.0 + 8.0 / 3.0)) == pytest.approx(np.sqrt(0.25 + 8.0 / 3.0))
    assert float(np.max(d.speed_at(np.linspace(0, 9, 9001)))) <= np.sqrt(0.25 + 8.0 / 3.0)


def test_unlimited_is_the_step_profile() -> None:
    d = DrivableProfile(STEP)
    assert not d.limited
    np.testing.assert_array_equal(d.knots, STEP.breakpoints)
    assert d.period == STEP.period
    a = Trajectory.from_profile(STEP, 1.0, 20.0)
    b = Trajectory.from_profile(d, 1.0, 20.0)
    np.testing.assert_array_equal(a.t, b.t)
    assert np.all(a.a == 0.0)


def test_period_matches_dense_integration() -> None:
    p = SpeedProfile([0.0, 4.0, 8.0, 8.5, 12.0], [1.0, 2.0, 0.3, 1.5])
    d = DrivableProfile(p, max_accel=0.5, max_decel=[1.0, 2.0, 1.0, 0.7])
    s = np.linspace(0.0, 12.0, 400_001)
    v = d.speed_at(s)
    assert np.all(v <= p.speed_at(s) * (1 + 1e-12))
    # trapezoid on 1/v: error O(h^2 max|(1/v)''|) with h = 3e-5 -> far below 1e-6
    assert d.period == pytest.approx(np.trapezoid(1.0 / v, s), rel=1e-7)
    # the speed never changes faster than the limits (finite differences of v² / 2)
    dv2 = np.diff(v**2) / np.diff(s) / 2.0
    assert np.max(dv2) <= 0.5 + 1e-6
    assert np.min(dv2) >= -2.0 - 1e-6


def test_trajectory_contract_and_exact_inverse() -> None:
    p = SpeedProfile([0.0, 4.0, 8.0, 8.5, 12.0], [1.0, 2.0, 0.3, 1.5])
    d = DrivableProfile(p, max_accel=0.5, max_decel=1.0)
    tr = Trajectory.from_profile(d, start=3.0, duration=40.0)
    pos, vel = _knot_errors(tr)
    assert pos < 1e-9
    assert vel < 1e-9
    assert tr.v[0] == pytest.approx(1.0)  # already in the periodic motion at v_d(3) = 1
    q = np.linspace(tr.s[0], tr.s[-1], 777)
    np.testing.assert_allclose(tr.position(tr.time_at(q)), q, atol=1e-9)
    np.testing.assert_allclose(tr.time_at(q), d.time_to(q) - d.time_to(3.0), atol=1e-9)
    assert tr.peak_accel == pytest.approx(0.5)
    assert tr.peak_decel == pytest.approx(1.0)
    back = Trajectory(**tr.to_dict())
    np.testing.assert_array_equal(back.a, tr.a)


def test_from_rest_ramps_up() -> None:
    # From rest at s = 0 in the 1 m/s cell, a = 0.5: v² = s, reaches 1 m/s at s = 1 after 2 s.
    d = DrivableProfile(STEP, max_accel=0.5, max_decel=1.0)
    tr = Trajectory.from_profile(d, start=0.0, duration=10.0, from_rest=True)
    assert tr.v[0] == 0.0
    assert float(tr.position(2.0)) == pytest.approx(1.0, abs=1e-12)
    assert float(tr.speed_at(2.0)) == pytest.approx(1.0, abs=1e-12)
    # afterwards the periodic motion, 2 s behind the one already moving at t = 0
    periodic = Trajectory.from_profile(d, start=0.0, duration=12.0)
    assert float(tr.position(10.0)) == pytest.approx(float(periodic.position(9.0)), abs=1e-9)
    assert max(_knot_errors(tr)) < 1e-9
    assert tr.peak_accel == pytest.approx(0.5)


def test_with_stops_brakes_and_reaccelerates() -> None:
    # 1 m/s on a 10 m loop; stop at s = 5 for 3 s with d = 0.5, a = 0.25:
    # braking from 1 m/s takes 2 s over 1 m (instead of 1 s), restarting takes 4 s over 2 m
    # (instead of 2 s), so the delay is 3 + 1 + 2 = 6 s.
    tr = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), 0.0, 20.0)
    w = tr.with_stops([(5.0, 3.0)], max_decel=0.5, max_accel=0.25)
    assert w.t_end == pytest.approx(26.0, abs=1e-9)
    assert float(w.time_at(5.0)) == pytest.approx(6.0, abs=1e-9)
    assert float(w.last_time_at(5.0)) == pytest.approx(9.0, abs=1e-9)
    assert float(w.position(8.0)) == 5.0  # waiting
    assert float(w.position(11.0)) == pytest.approx(5.0 + 0.125 * 2.0**2)  # s = 5 + a t^2 / 2
    assert max(_knot_errors(w)) < 1e-9
    assert w.peak_decel == pytest.approx(0.5)
    assert w.peak_accel == pytest.approx(0.25)
    # at="t": braking starts at t = 4 (s = 4), stops at 4 + 1/(2*0.5) = 5: the same motion
    w2 = tr.with_stops([(4.0, 3.0)], at="t", max_decel=0.5, max_accel=0.25)
    np.testing.assert_allclose(w2.t, w.t, atol=1e-9)


def test_too_close_to_brake_is_refused() -> None:
    tr = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), 0.0, 20.0)
    with pytest.raises(InputError, match=r"stops\[0\].*braking distance"):
        tr.with_stops([(0.5, 1.0)], max_decel=0.5)


def test_inconsistent_knots_are_refused() -> None:
    with pytest.raises(InputError, match="s\\[k\\+1\\] = s\\[k\\]"):
        Trajectory([0.0, 1.0], [0.0, 1.0], 5.0, v=[1.0, 1.0], a=[1.0, 0.0])
    with pytest.raises(InputError, match="max_accel\\[0\\] must be an acceleration > 0"):
        DrivableProfile(STEP, max_accel=[0.0, 1.0])


def test_split_and_concatenate_keep_the_motion() -> None:
    d = DrivableProfile(STEP, max_accel=1.0, max_decel=1.0)
    tr = Trajectory.from_profile(d, 0.0, 13.0)
    a, b = tr.split_at(4.5)
    joined = Trajectory.concatenate([a, b])
    q = np.linspace(0.0, 13.0, 101)
    np.testing.assert_allclose(joined.position(q), tr.position(q), atol=1e-12)
    np.testing.assert_allclose(joined.speed_at(q), tr.speed_at(q), atol=1e-12)


def _brute_envelope(p: SpeedProfile, aa: np.ndarray, ad: np.ndarray, s: np.ndarray) -> np.ndarray:
    """v_d(s)² by definition: min over cells i of the cap of i pushed along by the limits.

    For s after cell i (forward, up to one lap): c_i + 2 ∫_{end_i}^{s} a_max; before it:
    c_i + 2 ∫_{s}^{start_i} d_max. Integrals from cumulative sums over three laps; O(J N).
    """
    b, L = p.breakpoints, p.length
    c = p.speed**2
    J = c.size
    ell = np.diff(b)
    B3 = np.concatenate([b[:-1] + k * L for k in range(3)] + [[3 * L]])
    A_cum = np.concatenate(([0.0], np.cumsum(np.tile(2 * aa * ell, 3))))
    D_cum = np.concatenate(([0.0], np.cumsum(np.tile(2 * ad * ell, 3))))

    def integral(cum: np.ndarray, x: np.ndarray) -> np.ndarray:
        k = np.clip(np.searchsorted(B3, x, side="right") - 1, 0, 3 * J - 1)
        rate = np.diff(cum)[k] / np.diff(B3)[k]
        return cum[k] + rate * (x - B3[k])

    x = s + L  # in the middle lap
    out = np.full(s.shape, np.inf)
    for i in range(J):
        for lap in (0, 1, 2):
            lo, hi = b[i] + lap * L, b[i + 1] + lap * L
            inside = (x >= lo) & (x < hi)
            out = np.where(inside, np.minimum(out, c[i]), out)
            fwd = (x >= hi) & (x - hi <= L)
            out = np.where(
                fwd, np.minimum(out, c[i] + integral(A_cum, x) - integral(A_cum, hi)), out
            )
            bwd = (x < lo) & (lo - x <= L)
            out = np.where(
                bwd, np.minimum(out, c[i] + integral(D_cum, lo) - integral(D_cum, x)), out
            )
    return out


@pytest.mark.parametrize("seed", range(8))
def test_envelope_matches_the_definition(seed: int) -> None:
    rng = np.random.default_rng(seed)
    J = int(rng.integers(1, 9))
    b = np.concatenate(([0.0], np.cumsum(rng.uniform(0.05, 3.0, J))))
    p = SpeedProfile(b, rng.uniform(0.1, 2.0, J))
    aa = rng.uniform(0.05, 2.0, J)
    ad = rng.uniform(0.05, 2.0, J)
    d = DrivableProfile(p, aa, ad)
    s = np.linspace(0.0, p.length, 2001, endpoint=False)
    np.testing.assert_allclose(
        d.speed_at(s) ** 2, _brute_envelope(p, aa, ad, s), rtol=1e-9, atol=1e-12
    )
    # the acceleration on every piece is within the limits of its cell
    assert np.all(d.accel <= aa[d.cell] * (1 + 1e-9))
    assert np.all(-d.accel <= ad[d.cell] * (1 + 1e-9))


@pytest.mark.parametrize("limited", [False, True])
def test_start_just_below_a_lap_boundary(limited: bool) -> None:
    # s / L rounds up to 9 for the float just below 9 L: every lookup must agree on the lap.
    b = np.array([0.0, 1.3, 4.7, 9.1, 12.564303631251292])
    p = SpeedProfile(b, [0.4, 1.1, 0.7, 0.9])
    d = DrivableProfile(p, 0.5 if limited else None, 0.5 if limited else None)
    starts = [np.nextafter(k * p.length, 0.0) for k in range(1, 40)]
    assert any(s / p.length == round(s / p.length) for s in starts)  # the case occurs
    for start in starts:
        tr = Trajectory.from_profile(d, start, 30.0)
        assert tr.s[0] == start
        np.testing.assert_allclose(tr.time_at(tr.s[-1]), 30.0, atol=1e-9)
        # on the last piece, or (start = k L to rounding) already leaving on the first one
        v0 = float(tr.speed_at(0.0))
        assert min(abs(v0 - float(d.speed_at(x))) for x in (p.length - 1e-9, 0.0)) < 1e-6


@pytest.mark.parametrize("limited", [False, True])
def test_end_on_a_piece_boundary_after_a_large_t0(limited: bool) -> None:
    # Durations that end exactly where a piece ends, started at a large t0: the knot and the
    # end coincide to rounding only after the shift by t0.
    p = SpeedProfile([0.0, 1.3, 4.7, 9.1, 12.5], [0.4, 1.1, 0.7, 0.9])
    d = DrivableProfile(p, 0.5 if limited else None, 0.5 if limited else None)
    rng = np.random.default_rng(1)
    for t0 in rng.uniform(10.0, 1e4, 30):
        for j in range(1, d.e0.size + 1):
            dur = d.period + float(d.cumulative_times[j])
            tr = Trajectory.from_profile(d, 0.0, dur, float(t0))
            assert tr.t[0] == t0
            assert tr.t_end == t0 + dur
            assert np.all(np.diff(tr.t) > 0)


def test_equal_neighbouring_cells_make_no_zero_length_piece() -> None:
    # Two cells of equal speed between slower ones (the runtime's triangle solution): the
    # ramps meet the boundary with zero length on one side; no knot may repeat.
    p = SpeedProfile([0.0, 1.4, 2.8, 4.2, 5.6, 7.0], [0.2, 1.0, 1.0, 0.2, 1.0])
    d = DrivableProfile(p, 2.0, 2.0)
    assert np.all(np.diff(d.knots) > 0)
    assert np.all(np.isfinite(d.accel))
    tr = Trajectory.from_profile(d, 0.3, 50.0)
    assert max(_knot_errors(tr)) < 1e-9
