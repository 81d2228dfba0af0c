"""Exact event-driven simulation against hand-derived fields."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.errors import InputError
from persimon.geometry import ClosedPath, disk_coverage
from persimon.motion import SpeedProfile, Trajectory
from persimon.sim import simulate_arrays, steady_state_peak

from ._cases import arcs

UNIT = SpeedProfile.constant(10.0, 1.0)  # L = 10 m at 1 m/s: T = 10 s


def test_one_arc_peak_is_p_times_period_minus_tau_and_periodic() -> None:
    # Arc [2, 3], p = 1, c = 20, from s = 0 and Z = 0: Z(2) = 2, then -19/s to 0 at 2 + 2/19,
    # 0 until the exit at 3, +1/s for 9 s until the next entry at 12: peak 9 = p (T - tau),
    # every lap. At t = 100 the robot left the arc at 93: Z = 7.
    a = arcs(10.0, [[(2.0, 3.0)]])
    tr = Trajectory.from_profile(UNIT, 0.0, 100.0)
    r = simulate_arrays([a], [[20.0]], [1.0], [tr], 100.0, samples=201)
    assert r.peak_field == pytest.approx(9.0)
    assert r.final_field.tolist() == pytest.approx([7.0])
    assert r.peak_time.tolist() == pytest.approx([12.0])  # first reached at the 2nd entry
    # sample every 0.5 s: Z(2.5) = max(0, 2 - 19 * 0.5) = 0, Z(11.5) = 8.5, Z(12) = 9
    assert r.max_field[4] == pytest.approx(2.0)
    assert r.max_field[5] == 0.0
    assert r.max_field[23] == pytest.approx(8.5)
    assert r.max_field[24] == pytest.approx(9.0)
    # 10 laps, one entry and one exit each
    assert r.n_coverage_events == 20


def test_point_covered_by_two_arcs_of_a_self_crossing_path() -> None:
    # Arcs I1 = [1, 2] and I2 = [6, 8], p = 1, c = 4, v = 1: gaps after I1: 4 s, after I2:
    # 3 s (8 -> 11). Windows: 4, 3, 4 + 3 - (c - p) * 2 = 1, 3 + 4 - (c - p) * 1 = 4, so the
    # peak is 4 < p (T - tau) = 7: the field empties in each arc.
    a = arcs(10.0, [[(1.0, 2.0), (6.0, 8.0)]])
    tr = Trajectory.from_profile(UNIT, 0.0, 200.0)
    r = simulate_arrays([a], [[4.0]], [1.0], [tr], 200.0)
    assert r.peak_field == pytest.approx(4.0)
    assert r.peak_field < 7.0
    ss = steady_state_peak(a, UNIT, 4.0, 1.0)
    assert ss.peak.tolist() == pytest.approx([4.0])


def test_geometric_self_crossing_bowtie() -> None:
    # The point at the crossing (2, 2) of a bowtie is covered by two arcs, one per branch.
    bowtie = ClosedPath.polyline([[0, 0], [4, 4], [4, 0], [0, 4]])
    a = disk_coverage(bowtie, 0.5, [[2.0, 2.0]])
    assert a.counts().tolist() == [2]
    prof = SpeedProfile.constant(bowtie.length, 1.0)
    T = prof.period
    tau = float(a.covered_length()[0])
    p, c = 0.1, 1.0
    tr = Trajectory.from_profile(prof, 0.0, 60 * T)
    r = simulate_arrays([a], [[c]], [p], [tr], 60 * T)
    # Both gaps are equal by symmetry, each arc empties the field (c*0.5*tau > p * T/2 ...):
    # the peak is p times the longest gap, below p (T - tau).
    (s1, e1), (s2, e2) = a.arcs_of(0).tolist()
    gaps = [s2 - e1, s1 + bowtie.length - e2]
    assert r.peak_field == pytest.approx(p * max(gaps), rel=1e-9)
    assert r.peak_field < p * (T - tau) - 1e-6
    assert steady_state_peak(a, prof, c, p).peak[0] == pytest.approx(r.peak_field, rel=1e-9)


def test_wrap_around_arc_and_start_inside_it() -> None:
    # Arc [9, 11] crosses s = 0. Start at s = 9.5 (inside) with Z = 5, p = 1, c = 10:
    # -9/s empties the point at 5/9 s; covered until s = 11 at t = 1.5; +1/s for 8 s:
    # Z = 8 at t = 9.5 (next entry at s = 19), then the periodic peak 8 = p (T - tau).
    a = arcs(10.0, [[(9.0, 11.0)]])
    tr = Trajectory.from_profile(UNIT, 9.5, 40.0)
    r = simulate_arrays(
        [a], [[10.0]], [1.0], [tr], 40.0, initial_field=5.0, snapshot_times=[0.5, 1.5, 9.5]
    )
    assert r.snapshots[:, 0].tolist() == pytest.approx([0.5, 0.0, 8.0])
    assert r.peak_field == pytest.approx(8.0)


def test_stop_inside_an_arc_keeps_the_point_covered() -> None:
    # Arc [2, 3], p = 1, c = 20; a 5 s stop at s = 2.5: covered on [2, 8] instead of [2, 3],
    # so Z(10) = 2 (two seconds after leaving at t = 8) and the next entry is at t = 17.
    a = arcs(10.0, [[(2.0, 3.0)]])
    tr = Trajectory.from_profile(UNIT, 0.0, 40.0).with_stops([(2.5, 5.0)])
    r = simulate_arrays([a], [[20.0]], [1.0], [tr], 40.0, snapshot_times=[7.9, 10.0, 17.0])
    assert r.snapshots[:, 0].tolist() == pytest.approx([0.0, 2.0, 9.0])


def test_stop_at_the_arc_boundary_counts_as_covered() -> None:
    # Closed arc: waiting exactly at its end s = 3 keeps covering (disk boundary).
    a = arcs(10.0, [[(2.0, 3.0)]])
    tr = Trajectory.from_profile(UNIT, 0.0, 30.0).with_stops([(3.0, 4.0)])
    r = simulate_arrays([a], [[20.0]], [1.0], [tr], 30.0, snapshot_times=[6.9, 8.0])
    assert r.snapshots[:, 0].tolist() == pytest.approx([0.0, 1.0])


def test_two_robots_neither_stable_alone_stable_together() -> None:
    # Robot A: L = 10, v = 1, arc of 1 m: c tau/T = 5 * 0.1 = 0.5 < p = 1.
    # Robot B: L = 7, v = 1, arc of 1 m: 5/7 = 0.714 < 1. Together 1.214 > 1: stable.
    A = arcs(10.0, [[(3.0, 4.0)]])
    B = arcs(7.0, [[(0.5, 1.5)]])
    dur = 700.0
    ta = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), 0.0, dur)
    tb = Trajectory.from_profile(SpeedProfile.constant(7.0, 1.0), 2.0, dur)
    both = simulate_arrays([A, B], [[5.0], [5.0]], [1.0], [ta, tb], dur, initial_field=100.0)
    alone = simulate_arrays([A], [[5.0]], [1.0], [ta], dur, initial_field=100.0)
    # alone: +0.5 per... the field grows by p T - c tau = 5 per 10-s lap: about 100 + 350
    assert alone.final_field[0] > 400.0
    # together the drift is -0.214/s: 100 is consumed within ~470 s, then it stays small
    half = both.times > dur / 1.5
    assert both.max_field[half].max() < 15.0
    assert both.final_field[0] < 15.0


def test_consumption_of_two_robots_adds_and_the_clamp_is_on_the_total() -> None:
    # Both robots cover [0, 5] of a 10 m loop in phase; p = 1, c = 0.6 each: alone the
    # point never empties (0.6 < 1), together the net rate is -0.2 while covered.
    A = arcs(10.0, [[(0.0, 5.0)]])
    ta = Trajectory.from_profile(UNIT, 0.0, 10.0)
    r = simulate_arrays([A, A], [[0.6], [0.6]], [1.0], [ta, ta], 10.0, initial_field=0.5)
    # Z(5) = max(0, 0.5 - 0.2 * 5) = 0 (emptied at 2.5 s), Z(10) = 5
    assert r.final_field.tolist() == pytest.approx([5.0])


def test_chunking_does_not_change_the_result() -> None:
    rng = np.random.default_rng(1)
    a = arcs(10.0, [[(float(x), float(x) + 1.5)] for x in rng.uniform(0, 10, 50)])
    prof = SpeedProfile([0, 3, 6, 10], [1.0, 0.5, 2.0])
    tr = Trajectory.from_profile(prof, 1.0, 500.0)
    c = rng.uniform(1, 3, (1, 50))
    p = rng.uniform(0.05, 0.2, 50)
    one = simulate_arrays([a], c, p, [tr], 500.0, chunk_duration=500.0)
    many = simulate_arrays([a], c, p, [tr], 500.0, chunk_duration=3.7)
    np.testing.assert_allclose(many.final_field, one.final_field, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(many.peak_per_point, one.peak_per_point, rtol=1e-12)
    np.testing.assert_allclose(many.max_field, one.max_field, rtol=1e-12, atol=1e-12)


def test_true_production_changes_the_field_not_the_design() -> None:
    a = arcs(10.0, [[(2.0, 3.0)]])
    tr = Trajectory.from_profile(UNIT, 0.0, 100.0)
    r = simulate_arrays([a], [[20.0]], [1.0], [tr], 100.0, true_production=[1.5])
    assert r.peak_field == pytest.approx(1.5 * 9.0)


def test_random_production_is_reproducible_and_has_the_right_mean() -> None:
    # Uncovered point: Z(t) is the sum of all deposits, mean p t. p = 0.2, k = 50 -> rate 10/s,
    # sizes of mean 0.02; over 1000 s: mean 200, sd sqrt(2 * 10 * 1000) * 0.02 = 2.8.
    a = arcs(10.0, [[]])
    tr = Trajectory.from_profile(UNIT, 0.0, 1000.0)
    kw = {"random_production": 50.0, "seed": 7}
    r1 = simulate_arrays([a], [[1.0]], [0.2], [tr], 1000.0, **kw)
    r2 = simulate_arrays([a], [[1.0]], [0.2], [tr], 1000.0, **kw)
    assert r1.final_field.tolist() == r2.final_field.tolist()
    assert r1.final_field[0] == pytest.approx(200.0, abs=15.0)
    assert r1.n_deposits == pytest.approx(10_000, rel=0.05)
    r3 = simulate_arrays([a], [[1.0]], [0.2], [tr], 1000.0, random_production=50.0, seed=8)
    assert r3.final_field[0] != r1.final_field[0]


def test_bad_inputs_are_input_errors() -> None:
    a = arcs(10.0, [[(2.0, 3.0)]])
    tr = Trajectory.from_profile(UNIT, 0.0, 10.0)
    with pytest.raises(InputError, match="trajectory spans"):
        simulate_arrays([a], [[1.0]], [1.0], [tr], 20.0)
    with pytest.raises(InputError, match="initial field"):
        simulate_arrays([a], [[1.0]], [1.0], [tr], 5.0, initial_field=-1.0)
    with pytest.raises(InputError, match="one rate per point"):
        simulate_arrays([a], [[1.0]], [1.0, 2.0], [tr], 5.0)
    other = Trajectory.from_profile(SpeedProfile.constant(7.0, 1.0), 0.0, 10.0)
    with pytest.raises(InputError, match="length"):
        simulate_arrays([a], [[1.0]], [1.0], [other], 5.0)


def test_per_point_inputs_name_the_point_and_the_quantity() -> None:
    from persimon.sim._simulate import field_inputs

    z0, p = field_inputs(3, [0.1, 0.2, 0.3], 2.0, None)
    assert z0.tolist() == [2.0, 2.0, 2.0]
    assert p.tolist() == [0.1, 0.2, 0.3]
    with pytest.raises(InputError, match=r"initial field at points\[1\] must be finite and >= 0"):
        field_inputs(3, [0.1, 0.2, 0.3], [0.0, -1.0, 0.0], None)
    with pytest.raises(InputError, match=r"true production at points\[2\] must be finite"):
        field_inputs(3, [0.1, 0.2, 0.3], 0.0, [0.1, 0.1, float("nan")])
    with pytest.raises(InputError, match=r"true production must be one number or one value"):
        field_inputs(3, [0.1, 0.2, 0.3], 0.0, [0.1, 0.1])
    assert field_inputs(3, [0.1, 0.2, 0.3], 0.0, 0.5)[1].tolist() == [0.5, 0.5, 0.5]
