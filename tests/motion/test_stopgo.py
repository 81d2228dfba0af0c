"""Braking point and stop-and-go legs on a drivable profile, hand-derived."""

from __future__ import annotations

import pytest

from persimon.motion import DrivableProfile, Leg, SpeedProfile, braking_start

# Cells [0, 10) at 1 m/s and [10, 20) at 0.5 m/s, profile limits 0.25 m/s²: the profile
# slows down on [8.5, 10] (v² from 1 to 0.25 over (1 - 0.25) / (2 * 0.25) = 1.5 m).
DRV = DrivableProfile(SpeedProfile([0.0, 10.0, 20.0], [1.0, 0.5]), 0.25, 0.25)
STOP = 10.5


def test_braking_point_from_the_slow_stretch_before_the_stop() -> None:
    # d = 0.5: braking curve v² = 10.5 - s; on [10, 10.5] the profile has v² = 0.25, above
    # the curve for s > 10.25 = stop - 0.5² / (2 * 0.5); before 10 it stays below.
    assert braking_start(DRV, STOP, 0.5, 0.0) == (pytest.approx(10.25), 0.5)


def test_braking_point_further_back_when_the_robot_brakes_weaker_than_its_profile() -> None:
    # d = 0.2 < the profile's own 0.25: v² = 0.4 (10.5 - s) meets v² = 1 at s = 8.0, before
    # the profile's ramp (at 8.5 the profile's 1 is already above the curve's 0.8): the
    # robot must commit 2.5 m ahead, not v_stop² / (2d) = 0.625 m.
    assert braking_start(DRV, STOP, 0.2, 0.0) == (pytest.approx(8.0), 0.2)
    # With less room (previous exit at 9.0) it commits there and brakes harder: the profile's
    # v² at 9.0 is 1 - 0.5 * 0.5 = 0.75 over 1.5 m: d = 0.75 / 3 = 0.25.
    q, d = braking_start(DRV, STOP, 0.2, 9.0)
    assert (q, d) == (9.0, pytest.approx(0.25))


def test_stopping_and_going_legs() -> None:
    # From 8.0 at 1 m/s braking at 0.2 (below the profile all the way): rest at 10.5 after
    # v/d = 5 s; at 2.5 s: 8 + 2.5 - 0.1 * 2.5² = 9.875 m at 0.5 m/s.
    stop = Leg.stopping(DRV, 0.0, 8.0, 1.0, stop=STOP, dec=0.2, acc=0.5)
    assert stop.at_rest
    assert (stop.t_j, stop.s_j) == (pytest.approx(5.0), pytest.approx(STOP))
    assert stop.state(2.5) == (pytest.approx(9.875), pytest.approx(0.5))
    assert stop.time_at(11.0) == float("inf")
    # Restart at 7 s from rest at 0.5 m/s²: v² = s - 10.5 meets the profile's 0.25 at 10.75
    # after 1 s; then 2 m at 0.5 m/s to 12.75: 4 s more.
    go = Leg.going(DRV, 7.0, STOP, 0.0, acc=0.5)
    assert (go.t_j, go.s_j) == (pytest.approx(8.0), pytest.approx(10.75))
    assert go.time_at(12.75) == pytest.approx(12.0)
    tr = go.trajectory(12.0)
    assert tr is not None
    assert float(tr.speed_at(7.5)) == pytest.approx(0.25)
    assert float(tr.position(12.0)) == pytest.approx(12.75)
