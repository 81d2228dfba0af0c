"""The agent's reference follows the planned trajectory exactly; stops cost what the bound says."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from persimon.motion import SpeedProfile
from persimon.runtime import ReferenceMotion, read_log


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


DATA = Path(__file__).parent / "data"


def _logged(log: Path) -> tuple[np.ndarray, np.ndarray]:
    t: list[float] = []
    s: list[float] = []
    for rec in read_log(log):
        if rec["type"] == "pose":
            t += rec["t"]
            s += rec["s"]
    return np.asarray(t), np.asarray(s)


@pytest.mark.network
@pytest.mark.timeout(90)
def test_real_agent_drives_the_plan_at_any_speedup(tmp_path: Path) -> None:
    # One agent process, nothing in its way: its logged reference is the planned drivable
    # trajectory (Trajectory.from_profile of the same motion) to 1e-6 m, and the speedup
    # changes only the wall time, never the motion.
    from persimon.controllers import load_solution
    from persimon.runtime import planned_trajectory, robot_motion, run
    from persimon.scenario import load_scenario

    sc_path, sol_path = DATA / "solo.yaml", DATA / "solo_solution.json"
    sc = load_scenario(sc_path)
    motion = robot_motion(sc, load_solution(sol_path, sc), 0)
    plan = planned_trajectory(motion, float(sc.robots[0].start), 60.0)
    runs = {}
    for speedup in (20.0, 60.0):
        log = tmp_path / f"x{speedup:g}.jsonl"
        res = run(sc_path, sol_path, 40.0, speedup=speedup, log=log)
        assert res.exit_codes == {"a": 0}
        t, s = _logged(log)
        assert t[-1] > 39.0
        assert np.max(np.abs(s - plan.position(t))) < 1e-6
        runs[speedup] = (t, s)
        # The ramps brake before the slow stretch: the speed never exceeds the cell speed
        # of any arc length passed (1.0 m/s on [0, 2.5), 0.4 m/s after).
        v = np.diff(s) / np.diff(t)
        cell = np.where(np.mod(s[1:], motion.length) >= 2.5, 0.4, 1.0)
        cell_before = np.where(np.mod(s[:-1], motion.length) >= 2.5, 0.4, 1.0)
        assert np.all(v <= np.maximum(cell, cell_before) + 1e-9)
        assert np.all(v[(cell == 0.4) & (cell_before == 0.4)] <= 0.4 + 1e-9)
    (t1, s1), (t2, s2) = runs[20.0], runs[60.0]
    n = min(t1.size, t2.size)
    assert np.max(np.abs(t1[:n] - t2[:n])) < 1e-9
    assert np.max(np.abs(s1[:n] - s2[:n])) < 1e-9


def test_rejoin_time_is_the_trajectorys_inverse() -> None:
    # The drivable plan has cruise pieces whose acceleration is rounding noise (~1e-16): the
    # plan time of an arc length must still be Trajectory.time_at's (it once jumped 0.1 s,
    # a 0.1 m step in the reference at a rejoin).
    from persimon.motion import DrivableProfile
    from persimon.runtime import planned_trajectory

    L = 2 * math.pi * 1.5
    prof = DrivableProfile(SpeedProfile(np.array([0.0, L / 2, L]), np.array([1.0, 0.5])),
                           max_accel=3.57, max_decel=3.57)
    ref = ReferenceMotion(prof, 0.0, 3.57)
    tr = planned_trajectory(prof, 0.0, 100.0)
    s = np.linspace(0.01, 40.0, 997)
    got = np.array([ref.plan.time_at(float(x)) for x in s])
    assert np.max(np.abs(got - tr.time_at(s))) < 1e-9
