"""Trajectory: exact knots from a profile, stops, inverse queries, samples, split/join."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from persimon.errors import InputError
from persimon.geometry import ClosedPath
from persimon.motion import SpeedProfile, Trajectory, project_onto_path

# Cell 0 = [0, 1) at 0.5 m/s (2 s), cell 1 = [1, 3) at 2 m/s (1 s): L = 3 m, T = 3 s.
PROFILE = SpeedProfile([0.0, 1.0, 3.0], [0.5, 2.0])


def test_from_profile_has_a_knot_at_every_cell_crossing() -> None:
    # From s = 0.5: 1 s to reach 1 (0.5 m at 0.5 m/s), 1 s more to reach 3 (= 0 of lap 1),
    # then 2 s per cell 0 and 1 s per cell 1; t = 10 is the end of lap 3 cell 0: s = 10.
    tr = Trajectory.from_profile(PROFILE, start=0.5, duration=10.0)
    assert tr.t.tolist() == pytest.approx([0, 1, 2, 4, 5, 7, 8, 10])
    assert tr.s.tolist() == pytest.approx([0.5, 1, 3, 4, 6, 7, 9, 10])
    mids = 0.5 * (tr.s[:-1] + tr.s[1:])
    np.testing.assert_allclose(tr.speed, PROFILE.speed_at(mids))
    assert not tr.t.flags.writeable


def test_from_profile_t0_offsets_time_only() -> None:
    a = Trajectory.from_profile(PROFILE, 0.0, 7.0)
    b = Trajectory.from_profile(PROFILE, 0.0, 7.0, t0=100.0)
    np.testing.assert_allclose(b.t - 100.0, a.t)
    np.testing.assert_allclose(b.s, a.s)


def test_position_and_inverse() -> None:
    tr = Trajectory.from_profile(PROFILE, 0.0, 9.0)
    # at t = 2.5 the robot is 0.5 s into cell 1 at 2 m/s: s = 1 + 1 = 2
    assert float(tr.position(2.5)) == pytest.approx(2.0)
    t = np.linspace(0, 9, 37)
    np.testing.assert_allclose(tr.time_at(tr.position(t)), t, atol=1e-12)
    assert float(tr.time_at(-1.0)) == 0.0  # already passed at t0
    assert float(tr.time_at(100.0)) == np.inf  # never reached
    with pytest.raises(InputError, match="outside the trajectory"):
        tr.position(9.5)


def test_stops_keep_the_position_and_delay_the_rest() -> None:
    tr = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), 0.0, 20.0)
    st_ = tr.with_stops([(2.5, 5.0), (12.0, 1.0)])
    # stopped at s = 2.5 during [2.5, 7.5]; at s = 12 (orig t 12, now 17) for 1 s
    assert float(st_.position(5.0)) == 2.5
    assert float(st_.time_at(2.5)) == 2.5
    assert float(st_.last_time_at(2.5)) == 7.5
    assert float(st_.position(17.5)) == 12.0
    assert st_.t_end == pytest.approx(26.0)
    by_time = tr.with_stops([(12.0, 1.0), (2.5, 5.0)], at="t")  # order does not matter
    np.testing.assert_allclose(by_time.t, st_.t)
    np.testing.assert_allclose(by_time.s, st_.s)
    with pytest.raises(InputError, match="never reached"):
        tr.with_stops([(50.0, 1.0)])


def test_split_and_concatenate_round_trip() -> None:
    tr = Trajectory.from_profile(PROFILE, 0.2, 11.0).with_stops([(4.0, 2.0)])
    a, b = tr.split_at(5.3)
    assert a.t_end == b.t0 == 5.3
    j = Trajectory.concatenate([a, b])
    t = np.linspace(tr.t0, tr.t_end, 101)
    np.testing.assert_allclose(j.position(t), tr.position(t), atol=1e-12)
    with pytest.raises(InputError, match="does not continue"):
        Trajectory.concatenate([b, a])


def test_from_samples_validation() -> None:
    with pytest.raises(InputError, match="must not decrease"):
        Trajectory.from_samples([0, 1, 2], [0, 1, 0.5], 3.0)
    with pytest.raises(InputError, match="increase strictly"):
        Trajectory.from_samples([0, 1, 1], [0, 1, 2], 3.0)
    with pytest.raises(InputError, match="length"):
        Trajectory.from_samples([0, 1], [0, 1], 0.0)


def test_project_recorded_poses_unwraps_laps() -> None:
    sq = ClosedPath.polyline([[0, 0], [4, 0], [4, 4], [0, 4]])  # L = 16
    s_true = np.linspace(0.3, 40.0, 200)  # two and a half laps
    xy = sq.point_at(s_true) + 0.01 * np.array([0.0, 1.0])  # a little off the path
    s = project_onto_path(sq, xy)
    np.testing.assert_allclose(s, s_true, atol=0.02)
    tr = Trajectory.from_samples(np.arange(s.size, dtype=float), s, sq.length)
    assert tr.s[-1] == pytest.approx(40.0, abs=0.02)


def test_project_stays_on_its_branch_at_a_self_crossing() -> None:
    bowtie = ClosedPath.polyline([[0, 0], [4, 4], [4, 0], [0, 4]])  # crosses at (2, 2)
    s_true = np.linspace(0.1, bowtie.length * 1.5, 400)
    s = project_onto_path(bowtie, bowtie.point_at(s_true))
    np.testing.assert_allclose(s, s_true, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(
    speeds=st.lists(st.floats(0.1, 5.0), min_size=1, max_size=6),
    start=st.floats(0.0, 0.999),
    duration=st.floats(0.5, 50.0),
)
def test_from_profile_matches_the_profile_everywhere(
    speeds: list[float], start: float, duration: float
) -> None:
    J = len(speeds)
    prof = SpeedProfile(np.linspace(0.0, 2.0, J + 1), speeds)
    tr = Trajectory.from_profile(prof, start * 2.0, duration)
    assert tr.duration == pytest.approx(duration, rel=1e-12)
    t = np.linspace(0.0, duration, 50)
    np.testing.assert_allclose(
        tr.position(t), prof.position_after(t, start * 2.0), rtol=1e-10, atol=1e-9
    )


def test_start_on_a_breakpoint_many_laps_on_leaves_on_the_later_piece() -> None:
    # Found by the supervisor's hypothesis test: cells (1, 0.5, 1) m/s on a 25.687 m loop and
    # a restart at s = 10 L + L/3 computed in floating point (265.4348365542223), where
    # 10 L + knot[1] rounds to the other side of the start than reduce() does. The robot is
    # at the slow cell's entry: it leaves at 0.5 m/s and reaches 2L/3 after (L/3)/0.5 s.
    from persimon.motion import DrivableProfile, SpeedProfile, Trajectory

    L = 25.6872422471828
    d = DrivableProfile(SpeedProfile(np.linspace(0.0, L, 4), [1.0, 0.5, 1.0]))
    start = 265.4348365542223
    tr = Trajectory.from_profile(d, start, 33.6, 368.3)
    assert tr.v[0] == 0.5
    k = int(np.argmin(np.abs(tr.s - (10 * L + 2 * L / 3))))
    assert tr.t[k] - 368.3 == pytest.approx((L / 3) / 0.5, rel=1e-12)
