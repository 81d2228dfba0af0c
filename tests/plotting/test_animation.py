"""Animations: frames from the exact snapshots, waiting robots, GIF and MP4 files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from persimon.errors import InputError
from persimon.motion import Trajectory
from persimon.plotting import (
    animate,
    ensure_snapshots,
    frame_times,
    render_frames,
    robot_states,
    write_animation,
)
from persimon.sim import simulate


@pytest.fixture(scope="module")
def stopped_run(scenario: Any, solution: Any) -> tuple[Any, float]:
    """The optimal run with robot 'right' waiting 6 s at s = 1 m; returns (sim, t_stop)."""
    duration = 40.0
    prof = [r.profile for r in solution.robots]
    trs = [
        Trajectory.from_profile(prof[0], 0.0, duration),
        Trajectory.from_profile(prof[1], 0.0, duration).with_stops([(1.0, 6.0)]),
    ]
    # The robot leaves s = 0 at t = 0, so it reaches s = 1 m after time_to(1) seconds.
    t_stop = float(prof[1].time_to(1.0))
    snaps = np.sort(np.r_[np.linspace(0.0, duration, 9), t_stop + 3.0])
    sim = simulate(scenario, trs, duration, samples=100, snapshot_times=snaps)
    return sim, t_stop


def test_waiting_flags_cover_exactly_the_stop(scenario: Any, stopped_run: Any) -> None:
    sim, t_stop = stopped_run
    times = np.array([t_stop - 0.5, t_stop + 0.01, t_stop + 3.0, t_stop + 5.99, t_stop + 6.5])
    pos, waiting = robot_states(scenario, sim, times)
    assert waiting[:, 0].tolist() == [False] * 5
    assert waiting[:, 1].tolist() == [False, True, True, True, False]
    # While waiting, the robot stands at s = 1 m: on a circle of radius 0.6 about (3, 1),
    # angle 1 / 0.6 rad from the start (up to the polyline's length, 1e-4 relative).
    want = np.array([3.0 + 0.6 * np.cos(1 / 0.6), 1.0 + 0.6 * np.sin(1 / 0.6)])
    for k in (1, 2, 3):
        np.testing.assert_allclose(pos[k, 1], want, atol=2e-3)


def test_frames_follow_the_snapshots_and_show_the_waiting_robot(
    scenario: Any, stopped_run: Any
) -> None:
    sim, t_stop = stopped_run
    frames = render_frames(scenario, sim, n_frames=None, progress=False, dpi=40)
    np.testing.assert_array_equal(frames.times, sim.snapshot_times)
    assert frames.images.shape[0] == sim.snapshot_times.size
    assert frames.images.dtype == np.uint8
    k = int(np.flatnonzero(np.isclose(frames.times, t_stop + 3.0))[0])
    assert frames.waiting[k].tolist() == [False, True]
    assert not frames.waiting[0].any()
    # Consecutive frames differ (robots move, circles grow).
    diffs = [
        np.abs(frames.images[i + 1].astype(int) - frames.images[i]).sum()
        for i in range(len(frames) - 1)
    ]
    assert min(diffs) > 0


def test_frame_times_spread_over_the_snapshots(simulations: Any) -> None:
    opt, _ = simulations
    st = np.asarray(opt.snapshot_times)
    np.testing.assert_array_equal(frame_times(opt, 5), st[[0, 3, 6, 9, 12]])
    np.testing.assert_array_equal(frame_times(opt, None), st)


def test_gif_and_mp4_have_every_frame(scenario: Any, simulations: Any, tmp_path: Path) -> None:
    import imageio_ffmpeg
    from PIL import Image

    opt, _ = simulations
    gif, mp4 = tmp_path / "a.gif", tmp_path / "a.mp4"
    frames = animate(scenario, opt, [gif, mp4], n_frames=7, fps=5, dpi=40, progress=False)
    h, w = frames.images.shape[1:3]
    with Image.open(gif) as im:
        assert im.n_frames == 7
        assert im.size == (w, h)
        assert im.info["duration"] == 200  # ms per frame at 5 fps
    n, secs = imageio_ffmpeg.count_frames_and_secs(str(mp4))
    assert n == 7
    assert secs == pytest.approx(7 / 5, abs=0.05)


def test_ensure_snapshots_reruns_exactly(scenario: Any, solution: Any) -> None:
    duration = 30.0
    bare = simulate(scenario, solution, duration, samples=50)
    assert bare.snapshots is None
    rerun = ensure_snapshots(scenario, bare, n_frames=6)
    times = np.linspace(0.0, duration, 7)
    np.testing.assert_array_equal(rerun.snapshot_times, times)
    # Oracle: the simulator asked for these snapshots directly.
    direct = simulate(scenario, solution, duration, samples=50, snapshot_times=times)
    np.testing.assert_allclose(rerun.snapshots, direct.snapshots, rtol=1e-12, atol=1e-12)
    assert ensure_snapshots(scenario, direct) is direct


def test_ensure_snapshots_refuses_a_run_it_cannot_reproduce(scenario: Any, solution: Any) -> None:
    warm = simulate(scenario, solution, 20.0, samples=20, initial_field=5.0)
    with pytest.raises(InputError, match="does not reproduce it"):
        ensure_snapshots(scenario, warm)


def test_ensure_snapshots_refuses_a_warm_start_that_ends_like_a_cold_one(
    scenario: Any, solution: Any
) -> None:
    # A warm start that every point forgets by the end has the cold run's final field: the
    # final-field check alone accepted it and animated zero-start frames for a run that
    # started at 5. Oracle for "forgotten": the two direct runs end with the same field.
    duration = 400.0
    cold = simulate(scenario, solution, duration, samples=50)
    warm = simulate(scenario, solution, duration, samples=50, initial_field=0.5)
    np.testing.assert_allclose(warm.final_field, cold.final_field, rtol=1e-12, atol=1e-12)
    assert warm.peak_field > cold.peak_field or warm.max_field[0] > cold.max_field[0]
    with pytest.raises(InputError, match="does not reproduce it"):
        ensure_snapshots(scenario, warm)
    assert ensure_snapshots(scenario, cold).snapshots is not None


def test_bad_suffix_is_refused_and_nothing_written(
    scenario: Any, simulations: Any, tmp_path: Path
) -> None:
    opt, _ = simulations
    with pytest.raises(InputError, match=r"must end in \.gif or \.mp4"):
        animate(scenario, opt, tmp_path / "a.avi", n_frames=2, progress=False)
    frames = render_frames(scenario, opt, n_frames=2, progress=False, dpi=30)
    with pytest.raises(InputError, match=r"must end in \.gif or \.mp4"):
        write_animation(frames, tmp_path / "b.webm")
    assert list(tmp_path.iterdir()) == []
