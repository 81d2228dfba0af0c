"""The field and separations integrated from pose samples (monitor and replay)."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.runtime import FieldIntegrator, Track


def integrator(**kw) -> FieldIntegrator:
    # One point at the origin, production 1 /s, consumption 3 /s, footprint radius 0.5 m.
    return FieldIntegrator([[0.0, 0.0]], [1.0], [[3.0]] * kw.pop("robots", 1),
                           [0.5] * kw.pop("n_radii", 1), dt=0.05, max_gap=1.0, **kw)


def test_no_interpolation_across_a_restart() -> None:
    # Incarnation 1 stands on the point during [0, 1] s, incarnation 2 from 1.5 s. Between
    # them the robot is absent: the field grows 1 /s for 0.5 s, so Z(1.5) = 0.5 (it would be
    # 0 if the two lives were joined by interpolation).
    tr = Track()
    tr.extend([0.0, 0.5, 1.0], [0.0] * 3, [0.0] * 3, [0.0] * 3, seg=1)
    tr.extend([1.5, 2.0], [0.0] * 2, [0.0] * 2, [0.0] * 2, seg=2)
    fi = integrator()
    fi.advance(1.5, [tr])
    assert fi.Z[0] == pytest.approx(0.5, abs=1e-9)
    fi.advance(2.0, [tr])  # covered again: rate 1 − 3 = −2 /s empties 0.5 in 0.25 s
    assert fi.Z[0] == 0.0
    assert fi.peak_field == pytest.approx(0.5, abs=1e-9)


def test_a_gap_longer_than_max_gap_means_absent() -> None:
    tr = Track([0.0, 3.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    fi = integrator()
    fi.advance(3.0, [tr])
    assert fi.Z[0] == pytest.approx(3.0, abs=1e-9)


def test_min_separation_of_two_robots() -> None:
    # a stands at (0, 0); b moves from (1, 0) to (3, 0) in 2 s. The closest approach on the
    # step midpoints is at t = 0.025 s: distance 1.025 m.
    a = Track([0.0, 2.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    b = Track([0.0, 2.0], [1.0, 3.0], [0.0, 0.0], [0.0, 0.0])
    fi = FieldIntegrator([[5.0, 5.0]], [1.0], [[1.0], [1.0]], [0.1, 0.1], dt=0.05, max_gap=5.0)
    fi.advance(2.0, [a, b])
    assert fi.min_distance[0, 1] == pytest.approx(1.025)
    assert fi.min_distance_time[0, 1] == pytest.approx(0.025)
    assert len(fi.times) == 41
    np.testing.assert_allclose(np.diff(fi.times), 0.05)


def test_duplicate_and_out_of_order_samples_are_dropped() -> None:
    tr = Track()
    tr.extend([0.0, 0.1, 0.2], [0.0, 1.0, 2.0], [0.0] * 3, [0.0] * 3)
    tr.extend([0.1, 0.2, 0.3], [9.0, 9.0, 3.0], [0.0] * 3, [0.0] * 3)
    assert tr.t == [0.0, 0.1, 0.2, 0.3]
    assert tr.x == [0.0, 1.0, 2.0, 3.0]


def test_snapshots_at_the_first_grid_time_after_each_request() -> None:
    tr = Track([0.0, 3.0], [9.0, 9.0], [0.0, 0.0], [0.0, 0.0])  # never covers the point
    fi = FieldIntegrator([[0.0, 0.0]], [1.0], [[3.0]], [0.5], dt=0.1, max_gap=5.0,
                         snapshot_times=[0.0, 1.04, 2.0])
    fi.advance(3.0, [tr])
    np.testing.assert_allclose(fi.snap_times, [0.0, 1.1, 2.0])
    np.testing.assert_allclose(np.ravel(fi.snapshots), [0.0, 1.1, 2.0], atol=1e-9)
