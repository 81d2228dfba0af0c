"""The independent recomputation: τ, margin, slack and the exact single-robot peak."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.controllers import point_slack, solve, stability_margin, steady_state_peak
from persimon.controllers._verify import robot_tau
from persimon.motion import SpeedProfile

from ._helpers import arcs, problem, random_instance, robot


def test_tau_agrees_with_geometry_cell_overlap_method() -> None:
    # Two methods: time_to differences per arc (here) vs Φ @ slowness (persimon.geometry).
    pb = random_instance(11, 50, 1)
    a = pb.robots[0].arcs
    rng = np.random.default_rng(0)
    b = np.concatenate(([0.0], np.sort(rng.uniform(0, a.length, 9)), [a.length]))
    prof = SpeedProfile(b, rng.uniform(0.2, 2.0, 10))
    np.testing.assert_allclose(robot_tau(a, prof), a.tau(prof), rtol=1e-12, atol=1e-12)


def test_margin_and_slack_by_hand() -> None:
    # Constant speed 1 on L = 10: point 0 covered 3 s of 10, point 1 never (p = 0: not counted).
    # slack = 2·0.3 − 0.3 = 0.3 and 0 − 0 = 0; the margin ignores the uncovered zero-p point.
    pb = problem([0.3, 0.0], [robot("a", arcs(10.0, [[(2.0, 5.0)], []]), 2.0, 0.5, 2.0)])
    prof = [SpeedProfile.constant(10.0, 1.0)]
    np.testing.assert_allclose(point_slack(pb, prof), [0.3, 0.0])
    assert stability_margin(pb, prof) == pytest.approx(0.3)


def test_stability_margin_accepts_a_solution() -> None:
    pb = random_instance(5, 40, 2)
    sol = solve(pb)
    assert stability_margin(pb, sol) == pytest.approx(sol.stability_margin)


def test_steady_state_peak_by_hand_for_one_arc() -> None:
    # One arc of 3 s per 10 s lap, p = 0.3, c = 2: peak p (T − τ) = 0.3 · 7 = 2.1.
    a = arcs(10.0, [[(8.0, 11.0)]])  # wraps across s = 0
    peak = steady_state_peak(a, np.array([2.0]), np.array([0.3]), SpeedProfile.constant(10.0, 1.0))
    assert peak.tolist() == pytest.approx([2.1])


def test_steady_state_peak_is_inf_when_unstable() -> None:
    a = arcs(10.0, [[(0.0, 1.0)], []])
    peak = steady_state_peak(
        a, np.array([2.0, 1.0]), np.array([0.5, 0.1]), SpeedProfile.constant(10.0, 1.0)
    )
    assert np.isinf(peak).all()
