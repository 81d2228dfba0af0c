"""``min_distance_exact`` on constant-acceleration pieces (the motion of braking stops)."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.avoidance import min_distance_exact
from persimon.motion import Trajectory

# a: along y = 0 from x = -1 (a square loop, L = 40); b: along x = 0 from y = -1 upwards.
PATH_A = [[-1, 0], [9, 0], [9, -10], [-1, -10]]
PATH_B = [[0, -1], [0, 9], [-10, 9], [-10, -1]]


def test_a_braking_robot_against_a_cruising_one() -> None:
    # a brakes from 2 m/s at -1 m/s² (rest after 2 s, 2 m: at x = 1); b cruises at 1 m/s.
    # x_a(t) = -1 + 2t - t²/2, y_b(t) = -1 + t: the distance is smallest near t = 0.74, at
    # 0.332 m (|D|² = x_a² + y_b², a quartic); a piecewise-linear reading of the same knots
    # puts a at x = -1 + t, and both robots at the origin at t = 1 (distance 0). Oracle: a
    # dense sampling (never below the exact minimum).
    a = Trajectory([0.0, 2.0, 4.0], [0.0, 2.0, 2.0], 40.0, v=[2.0, 0.0, 0.0], a=[-1.0, 0.0, 0.0])
    b = Trajectory([0.0, 4.0], [0.0, 4.0], 40.0)
    d, when = min_distance_exact(PATH_A, a, PATH_B, b)
    t = np.linspace(0.0, 4.0, 400_001)
    xa = -1.0 + a.position(t)
    yb = -1.0 + b.position(t)
    dense = np.hypot(xa, yb)
    assert d <= float(np.min(dense)) + 1e-12
    assert d == pytest.approx(float(np.min(dense)), abs=1e-9)
    assert when == pytest.approx(float(t[np.argmin(dense)]), abs=1e-4)
    # and it differs from the piecewise-linear answer on the same knots
    linear = Trajectory([0.0, 2.0, 4.0], [0.0, 2.0, 2.0], 40.0)
    d_lin, _ = min_distance_exact(PATH_A, linear, PATH_B, b)
    assert d_lin == pytest.approx(0.0, abs=1e-12)
    assert d == pytest.approx(0.3318, abs=1e-4)
