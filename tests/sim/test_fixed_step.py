"""The fixed-step baseline converges to the exact simulator as the step shrinks."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.motion import SpeedProfile, Trajectory
from persimon.sim import simulate_arrays, simulate_fixed_step

from ._cases import arcs


def _case() -> tuple:
    rng = np.random.default_rng(3)
    starts = rng.uniform(0, 10, 30)
    a = arcs(10.0, [[(float(x), float(x) + 1.3)] for x in starts])
    prof = SpeedProfile([0.0, 4.1, 10.0], [1.0, 0.7])
    dur = 8 * prof.period
    tr = Trajectory.from_profile(prof, 0.37, dur)
    c = rng.uniform(2.0, 4.0, (1, 30))
    p = rng.uniform(0.1, 0.3, 30)
    return a, c, p, tr, dur


def test_error_shrinks_in_proportion_to_the_step() -> None:
    a, c, p, tr, dur = _case()
    exact = simulate_arrays([a], c, p, [tr], dur)
    errs = []
    for dt in (0.08, 0.04, 0.02, 0.01):
        fs = simulate_fixed_step([a], c, p, [tr], dur, dt)
        err = np.max(np.abs(fs.peak_per_point - exact.peak_per_point))
        # O(dt): entry/exit quantised to one step, each step off by at most (p + c) dt
        assert err <= 2 * (c.max() + p.max()) * dt
        errs.append(err)
    assert errs[-1] < errs[0] / 4  # three halvings: about 8x smaller
    fine = simulate_fixed_step([a], c, p, [tr], dur, 0.005)
    np.testing.assert_allclose(fine.final_field, exact.final_field, atol=0.05)
    np.testing.assert_allclose(fine.max_field, exact.max_field, atol=0.05)


def test_fixed_step_on_two_robots_and_a_wrap_around_arc() -> None:
    A = arcs(10.0, [[(9.0, 11.0)], [(4.0, 5.5)]])
    B = arcs(7.0, [[(0.5, 1.5)], [(6.5, 7.5)]])
    dur = 140.0
    ta = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), 0.0, dur)
    tb = Trajectory.from_profile(SpeedProfile([0, 3, 7], [0.8, 1.6]), 2.0, dur)
    c = [[5.0, 3.0], [4.0, 6.0]]
    exact = simulate_arrays([A, B], c, [1.0, 0.5], [ta, tb], dur, initial_field=3.0)
    fs = simulate_fixed_step([A, B], c, [1.0, 0.5], [ta, tb], dur, 0.004, initial_field=3.0)
    # O(dt) with a constant of about p + c per quantised entry or exit
    np.testing.assert_allclose(fs.peak_per_point, exact.peak_per_point, rtol=1e-2)
    np.testing.assert_allclose(fs.final_field, exact.final_field, atol=0.08)
    assert fs.method == "fixed-step"
    assert fs.dt == pytest.approx(0.004)
