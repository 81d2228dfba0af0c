"""Unicycle path tracking by dynamic feedback linearisation (theory §6).

A unicycle ``(x, y, θ)`` with forward speed ``ξ`` and turn rate ``ω`` follows a
time-parametrised reference ``p_ref(t) = γ(s(t))``. Adding ``ξ`` as a state makes the
input-output map from ``(ξ̇, ω)`` to ``(ẍ, ÿ)`` invertible wherever ``ξ ≠ 0``::

    ẍ = ξ̇ cos θ − ξ ω sin θ,      ÿ = ξ̇ sin θ + ξ ω cos θ

so commanding the Cartesian acceleration

    u = p̈_ref + k_d (ṗ_ref − ṗ) + k_p (p_ref − p)            (u = (u1, u2))

through ``ξ̇ = u1 cos θ + u2 sin θ`` and ``ω = (u2 cos θ − u1 sin θ) / ξ`` makes the tracking
error obey ``ë + k_d ė + k_p e = 0``.

Singularity at ``ξ = 0``. Two explicit rules keep the controller defined through stops and
restarts (the reference only ever stops and restarts smoothly, with bounded deceleration and
acceleration, see :class:`~persimon.runtime.ReferenceMotion`):

* **hold**: while the reference is at rest and ``ξ`` has decayed below the floor ``ξ_min``,
  the robot stands still (``ξ = 0``, ``ω = 0``); the pose is frozen, not regulated.
* **floor**: otherwise the division uses ``max(ξ, ξ_min)``, and ``ω`` is saturated at
  ``±ω_max``; on a restart from rest ``ξ`` grows from 0 through ``ξ̇ = u·(cos θ, sin θ)``
  while the heading is already the path's (the robot stopped on the path, tangent to it).

Forward speed is saturated to ``[0, v_max]`` (no reversing). The control is computed once per
step (zero-order hold, like a digital controller) and the unicycle is integrated over the
step with classical RK4.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from persimon.errors import InputError

__all__ = ["DFLTracker", "PathSampler", "Pose", "Reference", "TrackerGains"]


class Reference(NamedTuple):
    """Reference position (m), velocity (m/s) and acceleration (m/s²) at one instant."""

    px: float
    py: float
    vx: float
    vy: float
    ax: float
    ay: float

    @property
    def speed(self) -> float:
        """Reference speed ``|ṗ_ref|`` in m/s."""
        return math.hypot(self.vx, self.vy)


class Pose(NamedTuple):
    """Unicycle state: position (m), heading (rad) and forward speed ``ξ`` (m/s)."""

    x: float
    y: float
    theta: float
    xi: float


@dataclass(frozen=True)
class TrackerGains:
    """Gains and limits of :class:`DFLTracker`.

    Attributes
    ----------
    kp : float
        Position gain ``k_p`` in 1/s².
    kd : float
        Velocity gain ``k_d`` in 1/s (``2 √k_p`` is critically damped).
    v_max : float
        Largest forward speed in m/s.
    omega_max : float
        Largest turn rate magnitude in rad/s.
    xi_min : float
        Speed floor ``ξ_min`` (m/s) of the singularity rules (hold / floor).
    """

    kp: float = 9.0
    kd: float = 6.0
    v_max: float = 2.0
    omega_max: float = 6.0
    xi_min: float = 0.02

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "v_max", "omega_max", "xi_min"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                msg = f"tracker {name} must be a finite number > 0 (got {value})"
                raise InputError(msg)


class PathSampler:
    """Fast scalar evaluation of a closed polyline path: position, tangent and curvature.

    The agent evaluates its reference thousands of times per wall second; numpy calls on
    scalars cost tens of microseconds each, so this keeps plain Python lists and a bisection.

    Parameters
    ----------
    path : ClosedPath-like
        Anything with ``vertices (M, 2)``, ``cumulative (M + 1,)`` and, optionally, a signed
        per-vertex ``curvature (M,)`` (1/m) of the smooth curve it samples.

    Examples
    --------
    >>> class Square:
    ...     vertices = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    ...     cumulative = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    >>> ps = PathSampler(Square())
    >>> ps.point(1.5), ps.tangent(1.5), ps.point(4.25)
    ((1.0, 0.5), (0.0, 1.0), (0.25, 0.0))
    """

    def __init__(self, path: Any) -> None:
        v = np.asarray(path.vertices, dtype=np.float64)
        cum = np.asarray(path.cumulative, dtype=np.float64)
        seg = np.roll(v, -1, axis=0) - v
        lengths = np.diff(cum)
        self.length = float(cum[-1])
        self._cum = [float(c) for c in cum[:-1]]
        self._v = [(float(a), float(b)) for a, b in v]
        self._t = [(float(a / n), float(b / n)) for (a, b), n in zip(seg, lengths, strict=True)]
        self._len = [float(n) for n in lengths]
        kap = getattr(path, "curvature", None)
        self._k = None if kap is None else [float(k) for k in np.asarray(kap, dtype=np.float64)]

    def _locate(self, s: float) -> tuple[int, float]:
        sw = s % self.length
        k = bisect.bisect_right(self._cum, sw) - 1
        k = min(max(k, 0), len(self._cum) - 1)
        return k, sw - self._cum[k]

    def point(self, s: float) -> tuple[float, float]:
        """Position ``γ(s)`` in metres."""
        k, off = self._locate(s)
        (x, y), (tx, ty) = self._v[k], self._t[k]
        return x + off * tx, y + off * ty

    def tangent(self, s: float) -> tuple[float, float]:
        """Unit tangent at ``s`` (the outgoing segment at a vertex)."""
        return self._t[self._locate(s)[0]]

    def curvature(self, s: float) -> float:
        """Signed curvature (1/m, positive left) of the smooth source; 0 for a user polyline."""
        if self._k is None:
            return 0.0
        k, off = self._locate(s)
        frac = off / self._len[k]
        return (1.0 - frac) * self._k[k] + frac * self._k[(k + 1) % len(self._k)]

    def reference(self, s: float, sdot: float, sddot: float) -> Reference:
        """Reference at arc length ``s`` moving at ``ṡ`` (m/s) with ``s̈`` (m/s²).

        ``ṗ = ṡ t̂`` and ``p̈ = s̈ t̂ + ṡ² κ n̂`` with the left normal ``n̂``; a user polyline's
        corners have an impulsive curvature, fed forward as zero and left to the feedback.
        """
        k, off = self._locate(s)
        (x, y), (tx, ty) = self._v[k], self._t[k]
        kappa = 0.0
        if self._k is not None:
            frac = off / self._len[k]
            kappa = (1.0 - frac) * self._k[k] + frac * self._k[(k + 1) % len(self._k)]
        c = sdot * sdot * kappa
        return Reference(x + off * tx, y + off * ty, sdot * tx, sdot * ty,
                         sddot * tx - c * ty, sddot * ty + c * tx)


class DFLTracker:
    """Dynamic feedback linearisation tracker of one unicycle (theory §6).

    Parameters
    ----------
    pose : Pose
        Initial state ``(x, y, θ, ξ)``.
    gains : TrackerGains, optional
        Gains and limits.

    Examples
    --------
    A robot started 0.1 m beside a reference moving along the x axis at 0.5 m/s converges:

    >>> tr = DFLTracker(Pose(0.0, 0.1, 0.0, 0.5))
    >>> for k in range(400):   # the reference at the start of each step
    ...     tr.step(Reference(0.005 * k, 0.0, 0.5, 0.0, 0.0, 0.0), 0.01)
    >>> tr.error(Reference(0.5 * 4.0, 0.0, 0.5, 0.0, 0.0, 0.0)) < 1e-3
    True
    """

    def __init__(self, pose: Pose, gains: TrackerGains | None = None) -> None:
        self.gains = gains or TrackerGains()
        self.x, self.y, self.theta, self.xi = (float(v) for v in pose)
        self.holding = False

    @property
    def pose(self) -> Pose:
        """Current state ``(x, y, θ, ξ)``."""
        return Pose(self.x, self.y, self.theta, self.xi)

    def error(self, ref: Reference) -> float:
        """Distance (m) between the robot and the reference position."""
        return math.hypot(ref.px - self.x, ref.py - self.y)

    def control(self, ref: Reference) -> tuple[float, float]:
        """Forward acceleration ``ξ̇`` (m/s²) and turn rate ``ω`` (rad/s) for ``ref``.

        Applies the hold rule (both zero) when the reference is at rest and ``ξ < ξ_min``.
        """
        g = self.gains
        c, s = math.cos(self.theta), math.sin(self.theta)
        if ref.speed == 0.0 and self.xi < g.xi_min:
            self.holding = True
            return 0.0, 0.0
        self.holding = False
        u1 = ref.ax + g.kd * (ref.vx - self.xi * c) + g.kp * (ref.px - self.x)
        u2 = ref.ay + g.kd * (ref.vy - self.xi * s) + g.kp * (ref.py - self.y)
        acc = u1 * c + u2 * s
        omega = (u2 * c - u1 * s) / max(self.xi, g.xi_min)
        return acc, min(max(omega, -g.omega_max), g.omega_max)

    def step(self, ref: Reference, dt: float) -> None:
        """Advance the unicycle by ``dt`` seconds under the control for ``ref`` (held)."""
        acc, omega = self.control(ref)
        if self.holding:
            self.xi = 0.0
            return
        g = self.gains

        def f(th: float, xi: float) -> tuple[float, float, float, float]:
            xi = min(max(xi, 0.0), g.v_max)
            return xi * math.cos(th), xi * math.sin(th), omega, acc

        th0, xi0 = self.theta, self.xi
        k1 = f(th0, xi0)
        k2 = f(th0 + 0.5 * dt * k1[2], xi0 + 0.5 * dt * k1[3])
        k3 = f(th0 + 0.5 * dt * k2[2], xi0 + 0.5 * dt * k2[3])
        k4 = f(th0 + dt * k3[2], xi0 + dt * k3[3])
        w = dt / 6.0
        self.x += w * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        self.y += w * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        th = th0 + w * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        self.theta = math.atan2(math.sin(th), math.cos(th))
        self.xi = min(max(xi0 + dt * acc, 0.0), g.v_max)
