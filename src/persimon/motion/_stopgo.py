r"""Physical stop-and-go along a profile: braking to a stop point and re-accelerating.

With constant acceleration ``v²`` is linear in arc length (``_pieces``), so every motion here
is a lower envelope of lines in the ``(s, v²)`` plane:

* the profile's own motion ``E(s) = v_d(s)²`` (piecewise linear, periodic);
* a braking line to the stop point ``s*``: ``B(s) = 2 d (s* − s)``;
* a restart line from the state ``(s_g, u)`` where the robot is released:
  ``U(s) = u² + 2 a (s − s_g)``.

A robot told to stop follows ``min(E, U, B)`` to rest at ``s*``; released, it follows
``min(E, U)`` until it meets ``E`` again (it *rejoins* its profile) and then ``E``. Where ``E``
rises no faster than ``2a`` and falls no faster than ``2d`` (a drivable profile within the
limits) each cap crosses ``E`` once, so the braking starts at one point
(:func:`braking_start`) and the robot rejoins once. A :class:`Leg` is such a motion from a
given state: an explicit *head* of constant-acceleration knots (the ramps) followed either by
rest at the stop point or by the periodic motion of the profile from the rejoin point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from persimon.motion._drivable import DrivableProfile
from persimon.motion._pieces import _envelope
from persimon.motion._trajectory import Trajectory, merge_tiny_pieces

__all__ = ["Leg", "braking_start", "span_time"]

Line = tuple[float, float]  # (c, m): v² = c + m s


def span_time(drv: DrivableProfile, a: float, b: float) -> float:
    """Travel time (s) of the profile's motion from unwrapped ``a`` forward to ``b``."""
    if b <= a:
        return 0.0
    lap, _ = drv.reduce(a)
    shift = float(lap) * drv.length
    return float(drv.time_to(b - shift) - drv.time_to(a - shift))


def _pieces_between(drv: DrivableProfile, lo: float, hi: float) -> list[tuple[float, float, Line]]:
    """The profile's ``E`` on ``[lo, hi]`` (unwrapped): ``(u0, u1, line)`` per piece."""
    L = drv.length
    lap_a, rest = drv.reduce(lo)
    lap = float(lap_a)
    p = int(drv.piece_index(rest))
    N = drv.e0.size
    out: list[tuple[float, float, Line]] = []
    pos = lo
    while pos < hi:
        k0 = lap * L + float(drv.knots[p])
        k1 = lap * L + float(drv.knots[p + 1])
        slope = 2.0 * float(drv.accel[p])
        line = (float(drv.e0[p]) - slope * k0, slope)
        u1 = min(k1, hi)
        if u1 > pos:
            out.append((pos, u1, line))
        pos = max(pos, u1)
        p += 1
        if p == N:
            p, lap = 0, lap + 1.0
    return out


def braking_start(drv: DrivableProfile, stop: float, dec: float, lo: float
                  ) -> tuple[float, float]:
    """Where a robot on its profile must start braking to rest at ``stop``, and how hard.

    Returns ``(q, d)``: ``q`` is the first arc length in ``[lo, stop]`` (unwrapped, ``lo <=
    stop``) where ``E(s) > 2 d (stop − s)``, the last point from which the robot can still go
    on at its profile speed and stop at ``stop`` braking at ``d``; ``d = dec`` unless the
    robot is already too fast at ``lo`` (less room than the braking distance), where it
    brakes harder, ``d = E(lo) / (2 (stop − lo))``, from ``q = lo``. ``dec = inf``: ``q =
    stop`` (instantaneous stops).

    >>> from persimon.motion import SpeedProfile
    >>> d = DrivableProfile(SpeedProfile.constant(10.0, 1.0))
    >>> braking_start(d, 5.0, 0.5, 0.0)      # v²/2d = 1 m before the stop point
    (4.0, 0.5)
    """
    if not math.isfinite(dec) or stop <= lo:
        return stop, dec
    pieces = _pieces_between(drv, lo, stop)
    c0, m0 = pieces[0][2]
    e_lo = max(c0 + m0 * lo, 0.0)
    if e_lo > 2.0 * dec * (stop - lo) * (1.0 + 1e-12):
        return lo, e_lo / (2.0 * (stop - lo))
    for u0, u1, (c, m) in pieces:
        f0 = c + m * u0 - 2.0 * dec * (stop - u0)
        f1 = c + m * u1 - 2.0 * dec * (stop - u1)
        if f0 > 0:
            return u0, dec
        if f1 > 0:
            return u0 + (-f0) / (f1 - f0) * (u1 - u0), dec
    return stop, dec


@dataclass(frozen=True, eq=False)
class Leg:
    """Motion from the state ``(t0, s0, v0)``: ramps (``head``), then rest or the profile.

    Build it with :meth:`stopping` (brake to rest at a stop point) or :meth:`going` (restart
    and rejoin the profile). ``head`` spans ``[t0, t_j]``; after it the robot rests at
    ``s_j`` (``at_rest``) or follows the profile's periodic motion from ``s_j`` at ``t_j``.

    Examples
    --------
    >>> from persimon.motion import SpeedProfile
    >>> d = DrivableProfile(SpeedProfile.constant(10.0, 1.0))
    >>> b = Leg.stopping(d, 0.0, 4.0, 1.0, stop=5.0, dec=0.5, acc=0.5)  # 1 m in 2 s to rest
    >>> b.t_j, b.s_j, b.at_rest
    (2.0, 5.0, True)
    >>> g = Leg.going(d, 7.0, 5.0, 0.0, acc=0.5)     # from rest: 1 m in 2 s back to 1 m/s
    >>> g.t_j, g.s_j, float(g.time_at(8.0))          # then 2 m more at 1 m/s
    (9.0, 6.0, 11.0)
    """

    drv: DrivableProfile
    t0: float
    s0: float
    head: Trajectory | None
    at_rest: bool
    t_j: float
    s_j: float

    # ------------------------------------------------------------------ constructors
    @classmethod
    def stopping(cls, drv: DrivableProfile, t0: float, s0: float, v0: float, *, stop: float,
                 dec: float, acc: float) -> Leg:
        """Brake at ``dec`` (harder if needed to rest at ``stop``) along ``min(E, U, B)``."""
        if stop <= s0:
            return cls(drv, t0, s0, None, True, t0, s0)
        if v0 * v0 > 2.0 * dec * (stop - s0):
            dec = v0 * v0 / (2.0 * (stop - s0))
        brake = (2.0 * dec * stop, -2.0 * dec) if math.isfinite(dec) else None
        return cls._walk(drv, t0, s0, v0, acc, stop, brake)

    @classmethod
    def going(cls, drv: DrivableProfile, t0: float, s0: float, v0: float, *, acc: float
              ) -> Leg:
        """Re-accelerate at ``acc`` from speed ``v0`` until the motion meets the profile."""
        return cls._walk(drv, t0, s0, v0, acc, None, None)

    @classmethod
    def cruising(cls, drv: DrivableProfile, t0: float, s0: float) -> Leg:
        """On the profile from ``s0`` at ``t0`` (no ramps)."""
        return cls(drv, t0, s0, None, False, t0, s0)

    @classmethod
    def _walk(cls, drv: DrivableProfile, t0: float, s0: float, v0: float, acc: float,
              stop: float | None, brake: Line | None) -> Leg:
        e_here = float(drv.speed_at(s0)) ** 2
        # Below the profile: capped by the restart line through the current state.
        up: Line | None = None
        if math.isfinite(acc) and v0 * v0 < e_here * (1.0 - 1e-12):
            up = (v0 * v0 - 2.0 * acc * s0, 2.0 * acc)
        if up is None and stop is None:
            return cls.cruising(drv, t0, s0)
        # Far enough for the restart to meet any speed of the profile, or to the stop point.
        top = float(np.max(np.maximum(drv.e0, drv.e1)))
        hi = stop if stop is not None else s0 + top / (2.0 * acc) + drv.length
        rows: list[tuple[float, float, float]] = [(t0, s0, v0)]
        accs: list[float] = []  # the line's slope / 2 on each piece: exactly ±acc, ±dec
        joined = False
        for u0, u1, e_line in _pieces_between(drv, s0, hi):
            caps = [e_line] + [ln for ln in (up, brake) if ln is not None]
            for w0, w1, ln in _envelope(caps, u0, u1):
                if ln == e_line and up is not None and ln != up:
                    up = None  # rejoined the profile: it governs from here
                if up is None and stop is None:
                    joined = True
                    break
                f0 = max(ln[0] + ln[1] * w0, 0.0)
                f1 = max(ln[0] + ln[1] * w1, 0.0)
                if brake is not None and w1 >= stop:  # type: ignore[operator]
                    f1 = 0.0
                v_a, v_b = math.sqrt(f0), math.sqrt(f1)
                if v_a + v_b <= 0.0:
                    continue
                # v is the speed just after a knot: a profile without limits jumps there.
                rows[-1] = (rows[-1][0], rows[-1][1], v_a)
                rows.append((rows[-1][0] + 2.0 * (w1 - w0) / (v_a + v_b), w1, v_b))
                accs.append(0.5 * ln[1])
            if joined:
                break
        t = np.array([r[0] for r in rows])
        s = np.maximum.accumulate(np.array([r[1] for r in rows]))
        v = np.array([r[2] for r in rows])
        a = np.array([*accs, 0.0])
        if t.size < 2 or t[-1] <= t[0]:
            if stop is not None:
                return cls(drv, t0, s0, None, True, t0, s0)
            return cls.cruising(drv, t0, s0)
        if brake is not None:
            v[-1] = 0.0
        # Sub-pieces too short to move a float time carry no motion; drop them.
        t, s, v, a = merge_tiny_pieces(t, s, v, a)
        keep = np.concatenate(([True], np.diff(t) > 0))
        t, s, v, a = t[keep], s[keep], v[keep], a[keep]
        head = Trajectory(t, s, drv.length, v, a)
        return cls(drv, t0, s0, head, stop is not None, float(t[-1]), float(s[-1]))

    # ------------------------------------------------------------------ queries
    def time_at(self, u: float) -> float:
        """First time (s) the robot reaches unwrapped ``u`` (m, ``>= s0``); inf if never."""
        if self.head is not None and u <= self.s_j:
            return float(self.head.time_at(u))
        if self.at_rest:
            return math.inf if u > self.s_j else self.t_j
        return self.t_j + span_time(self.drv, self.s_j, u)

    def state(self, t: float) -> tuple[float, float]:
        """``(s, v)`` at time ``t >= t0``: unwrapped arc length (m) and speed (m/s)."""
        if self.head is not None and t <= self.t_j:
            return float(self.head.position(t)), float(self.head.speed_at(t))
        if self.at_rest:
            return self.s_j, 0.0
        s = float(self.drv.position_after(t - self.t_j, self.s_j))
        return s, float(self.drv.speed_at(s))

    def trajectory(self, t_end: float) -> Trajectory | None:
        """The motion on ``[t0, t_end]`` (None if empty), knots exact at every piece end."""
        if t_end <= self.t0:
            return None
        L = self.drv.length
        parts: list[Trajectory] = []
        if self.head is not None:
            if t_end < self.t_j:
                return self.head.split_at(t_end)[0] if t_end > self.t0 else None
            parts.append(self.head)
        if t_end > self.t_j:
            if self.at_rest:
                parts.append(Trajectory([self.t_j, t_end], [self.s_j, self.s_j], L,
                                        [0.0, 0.0], [0.0, 0.0]))
            else:
                parts.append(Trajectory.from_profile(self.drv, self.s_j, t_end - self.t_j,
                                                     self.t_j))
        return Trajectory.concatenate(parts, tol=1e-7) if len(parts) > 1 else parts[0]
