"""DFL tracking (theory §6): error bounds on a circle, a rounded rectangle, stops and restarts."""

from __future__ import annotations

import math

import pytest

from persimon.geometry import ClosedPath
from persimon.motion import SpeedProfile
from persimon.runtime import (
    DEFAULT_TRACKING_MARGIN,
    DFLTracker,
    PathSampler,
    Pose,
    Reference,
    ReferenceMotion,
    TrackerGains,
)


def circle_reference(t: float, R: float = 2.0, v: float = 0.8) -> Reference:
    # Exact circle, independent of ClosedPath: p = R (cos wt, sin wt), w = v / R,
    # ṗ = v (−sin, cos), p̈ = −v²/R (cos, sin).
    w = v / R
    c, s = math.cos(w * t), math.sin(w * t)
    return Reference(R * c, R * s, -v * s, v * c, -v * v / R * c, -v * v / R * s)


def test_circle_error_is_tiny_with_exact_feedforward() -> None:
    r0 = circle_reference(0.0)
    tr = DFLTracker(Pose(r0.px, r0.py, math.pi / 2, 0.8))
    dt, worst = 0.01, 0.0
    for k in range(1, 3001):
        tr.step(circle_reference((k - 1) * dt), dt)
        worst = max(worst, tr.error(circle_reference(k * dt)))
    # Zero-order hold of the control over dt = 0.01 s: an O(dt²) position drift per step that
    # the feedback removes; measured 2e-4 m.
    assert worst < 2e-3


def test_circle_converges_from_an_offset_start() -> None:
    tr = DFLTracker(Pose(2.3, -0.2, math.pi / 2 + 0.3, 0.5))
    dt = 0.01
    for k in range(1, 1001):
        tr.step(circle_reference((k - 1) * dt), dt)
    assert tr.error(circle_reference(1000 * dt)) < 1e-3


def run_path(path: ClosedPath, v: float, a: float, steps: int,
             stop_at: tuple[int, int] | None = None) -> tuple[float, DFLTracker, list[float]]:
    ps = PathSampler(path)
    ref = ReferenceMotion(SpeedProfile.constant(path.length, v), 0.0, a)
    r = ps.reference(0.0, v, 0.0)
    tr = DFLTracker(Pose(r.px, r.py, math.atan2(r.vy, r.vx), v))
    worst, xis = 0.0, []
    for k in range(steps):
        if stop_at and k == stop_at[0]:
            ref.brake_to(ref.s + ref.braking_distance())
        if stop_at and k == stop_at[1]:
            ref.release()
        ref.advance(0.01)
        r = ps.reference(ref.s, ref.sdot, ref.sddot)
        tr.step(r, 0.01)
        worst = max(worst, tr.error(r))
        xis.append(tr.xi)
    return worst, tr, xis


@pytest.mark.parametrize("v", [0.5, 1.0])
def test_rounded_rectangle_error_below_the_stated_margin(v: float) -> None:
    path = ClosedPath.rounded_rectangle([0, 0], 4.0, 3.0, 0.6, tolerance=0.002)
    worst, _, _ = run_path(path, v, 1.0, int(2 * path.length / v / 0.01))
    assert worst < DEFAULT_TRACKING_MARGIN


def test_stop_and_restart_do_not_blow_up() -> None:
    path = ClosedPath.circle([0, 0], 1.5, tolerance=0.002)
    worst, tr, xis = run_path(path, 1.0, 1.0, 1500, stop_at=(300, 700))
    assert all(math.isfinite(x) for x in tr.pose)
    # At rest in the middle (hold rule), back at full speed at the end.
    assert min(xis[400:700]) == 0.0
    assert xis[-1] == pytest.approx(1.0, abs=1e-2)
    assert worst < DEFAULT_TRACKING_MARGIN


def test_restart_from_rest_with_a_speed_step_stays_bounded() -> None:
    # A reference that jumps from rest to 0.5 m/s (no ramp): the singular case ξ = 0 with a
    # moving reference. The floor rule keeps ω finite; the error peaks near the classic
    # critically-damped step response Δv / (√kp · e) = 0.5 / (3 e) ≈ 0.061 m.
    tr = DFLTracker(Pose(0.0, 0.0, 0.0, 0.0))
    worst = 0.0
    for k in range(500):
        tr.step(Reference(0.005 * k, 0.0, 0.5, 0.0, 0.0, 0.0), 0.01)
        worst = max(worst, tr.error(Reference(0.005 * (k + 1), 0.0, 0.5, 0.0, 0.0, 0.0)))
    assert worst < 0.5 / (3 * math.e) * 1.1
    assert tr.error(Reference(2.5, 0.0, 0.5, 0.0, 0.0, 0.0)) < 1e-3


def test_polyline_corners_error_is_bounded() -> None:
    # A user polyline has impulsive curvature at its corners (fed forward as zero): the robot
    # cuts each 90° corner. Bound measured at 1 m/s with the default gains: 0.21 m.
    square = ClosedPath.polyline([[0, 0], [4, 0], [4, 3], [0, 3]])
    worst, _, _ = run_path(square, 1.0, 1.0, 2800)
    assert 0.05 < worst < 0.25


def test_turn_rate_saturation_is_respected() -> None:
    g = TrackerGains(omega_max=1.0)
    tr = DFLTracker(Pose(0.0, 0.0, 0.0, 0.01), g)
    _, omega = tr.control(Reference(0.0, 1.0, 0.0, 1.0, 0.0, 0.0))
    assert omega == 1.0


def test_brake_lands_on_the_target() -> None:
    ref = ReferenceMotion(SpeedProfile.constant(10.0, 1.0), 0.0, 2.0)
    ref.brake_to(0.3)  # 0.25 m would be the braking distance at 2 m/s²: 0.3 is reachable
    for _ in range(200):
        ref.advance(0.01)
    assert ref.mode == "halt"
    assert ref.s == pytest.approx(0.3, abs=1e-9)
