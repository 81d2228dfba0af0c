"""The agent's reference follows the planned trajectory exactly; stops cost what the bound says."""

from __future__ import annotations

import math

import numpy as np
import pytest

from persimon.motion import SpeedProfile
from persimon.runtime import ReferenceMotion


def test_unperturbed_reference_is_the_planned_motion() -> None:
    # Profile: cell [0, 1) at 0.5 m/s (2 s), cell [1, 3) at 2 m/s (1 s): period 3 s. By hand,
    # from s = 0 at t = 0: s(t) = 0.5 t on [0, 2], 1 + 2 (t - 2) on [2, 3], then + 3 m per 3 s.
    prof = SpeedProfile([0.0, 1.0, 3.0], [0.5, 2.0])
    ref = ReferenceMotion(prof, 0.0, 1.0)
    dt, worst = 0.01, 0.0
    for k in range(1, 6001):   # 60 s, 20 laps
        ref.advance(dt)
        t = k * dt
        lap, tw = divmod(t, 3.0)
        s_hand = 3.0 * lap + (0.5 * tw if tw <= 2.0 else 1.0 + 2.0 * (tw - 2.0))
        worst = max(worst, abs(ref.s - s_hand))
        assert ref.mode == "follow"
    assert worst < 1e-6
    assert ref.delay == pytest.approx(0.0, abs=1e-9)


def test_reference_reproduces_simulate_trajectory() -> None:
    from persimon.runtime import planned_trajectory

    prof = SpeedProfile([0.0, 1.3, 2.0, 5.0], [0.4, 1.1, 0.7])
    ref = ReferenceMotion(prof, 0.7, 1.0)
    tr = planned_trajectory(prof, 0.7, 1000.0)
    ts, ss = [], []
    for k in range(1, 70001):   # 700 s: crosses the plan's 600 s chunk
        ref.advance(0.01)
        if k % 7 == 0:
            ts.append(k * 0.01)
            ss.append(ref.s)
    assert np.max(np.abs(np.asarray(ss) - tr.position(np.asarray(ts)))) < 1e-6


def test_stop_costs_the_wait_plus_braking_and_restart_losses() -> None:
    # 1 m/s, braking at d = 2 m/s² onto a point v²/2d = 0.25 m ahead: rest after 0.5 s, held
    # 2 s, restart at a = 1 m/s² (1 s, 0.5 m). At s = 0.75 m the plan is at t = 0.75 s and
    # the robot at 3.5 s: lost 2.75 s = wait 2 + v/2d 0.25 + v/2a 0.5 (the bound's formula).
    prof = SpeedProfile.constant(10.0, 1.0)
    ref = ReferenceMotion(prof, 0.0, 2.0, 1.0)
    dt = 0.01
    ref.brake_to(0.25)
    speeds = []
    for k in range(1, 501):
        if k == 251:
            assert ref.mode == "halt"
            ref.release()
        ref.advance(dt)
        speeds.append((ref.s, ref.sdot))
        assert ref.sdot <= float(prof.speed_at(ref.s)) + 1e-12
    assert ref.mode == "follow"
    assert ref.delay == pytest.approx(2.0 + 0.25 + 0.5, abs=dt)


def test_restart_never_exceeds_the_planned_speed_of_a_slower_cell() -> None:
    # Restart from rest at s = 0.9 m just before a cell at 0.3 m/s: the ramp is capped by the
    # planned speed at every arc length it reaches.
    prof = SpeedProfile([0.0, 1.0, 2.0, 4.0], [1.0, 0.3, 1.5])
    ref = ReferenceMotion(prof, 0.9, 1.0, 1.0, at_rest=True)
    for _ in range(2000):
        ref.advance(0.01)
        assert ref.sdot <= float(prof.speed_at(ref.s)) + 1e-12 or math.isclose(
            ref.s % 4.0, 1.0, abs_tol=1e-9)
    assert ref.mode == "follow"
