"""Quadrotor tracking at constant altitude: a point mass with thrust and tilt limits.

A quadrotor's position is a differentially flat output: the desired acceleration ``a`` fixes
the thrust vector ``m (a + g e_z)``, hence the attitude (tilt ``φ = atan(|a_h| / g)`` towards
``a_h``) and the thrust ``m √(g² + |a_h|²)``. At constant altitude the horizontal
acceleration is therefore any vector with ``|a_h| <= g tan φ_max`` (the model's
``acceleration_bound``, which also respects the thrust limit). The tracker commands

    a = p̈_ref + k_d (ṗ_ref − ṗ) + k_p (p_ref − p),     saturated to |a| <= g tan φ_max,

holds it over the step (zero-order hold) and integrates the point mass exactly. The error
obeys ``ë + k_d ė + k_p e = 0`` while unsaturated; at a stop the reference rests and the
robot hovers on it (position hold, no singularity: nothing divides by the speed).
"""

from __future__ import annotations

import math
from typing import Any

from persimon.runtime._tracking import Reference, TrackerGains

__all__ = ["PointMassTracker"]


class PointMassTracker:
    """Flatness-based tracker of a quadrotor flying at constant altitude.

    Parameters
    ----------
    x, y : float
        Initial position (m).
    vx, vy : float
        Initial horizontal velocity (m/s).
    max_accel : float
        Horizontal acceleration bound ``g tan φ_max`` (m/s²).
    gains : TrackerGains, optional
        ``kp``, ``kd`` (the unicycle's limits do not apply).

    Examples
    --------
    Hover: a reference at rest and a robot on it stay put.

    >>> tr = PointMassTracker(1.0, 2.0, 0.0, 0.0, 3.0)
    >>> for _ in range(100):
    ...     tr.step(Reference(1.0, 2.0, 0.0, 0.0, 0.0, 0.0), 0.01)
    >>> (tr.x, tr.y, tr.xi)
    (1.0, 2.0, 0.0)
    """

    def __init__(self, x: float, y: float, vx: float, vy: float, max_accel: float,
                 gains: TrackerGains | None = None) -> None:
        self.gains = gains or TrackerGains()
        self.x, self.y, self.vx, self.vy = float(x), float(y), float(vx), float(vy)
        self.max_accel = float(max_accel)
        self.theta = math.atan2(vy, vx) if (vx or vy) else 0.0
        self.holding = False
        self.saturated = 0

    @property
    def xi(self) -> float:
        """Horizontal speed (m/s)."""
        return math.hypot(self.vx, self.vy)

    def error(self, ref: Reference) -> float:
        """Distance (m) between the robot and the reference position."""
        return math.hypot(ref.px - self.x, ref.py - self.y)

    def control(self, ref: Reference) -> tuple[float, float]:
        """Commanded horizontal acceleration (m/s²), saturated to the tilt bound."""
        g = self.gains
        ax = ref.ax + g.kd * (ref.vx - self.vx) + g.kp * (ref.px - self.x)
        ay = ref.ay + g.kd * (ref.vy - self.vy) + g.kp * (ref.py - self.y)
        n = math.hypot(ax, ay)
        if n > self.max_accel:
            self.saturated += 1
            ax, ay = ax * self.max_accel / n, ay * self.max_accel / n
        return ax, ay

    def step(self, ref: Reference, dt: float) -> None:
        """Advance ``dt`` seconds under the control for ``ref`` (held; exact integration)."""
        ax, ay = self.control(ref)
        self.x += self.vx * dt + 0.5 * ax * dt * dt
        self.y += self.vy * dt + 0.5 * ay * dt * dt
        self.vx += ax * dt
        self.vy += ay * dt
        self.holding = ref.speed == 0.0 and self.xi == 0.0
        if self.xi > 1e-9:
            self.theta = math.atan2(self.vy, self.vx)

    @property
    def pose(self) -> Any:
        """``(x, y, θ, speed)``."""
        return (self.x, self.y, self.theta, self.xi)
