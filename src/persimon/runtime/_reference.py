"""The agent's reference ``s(t)``: the planned :class:`~persimon.motion.Trajectory`, with stops.

The reference *is* the trajectory ``simulate`` uses for the robot's profile (built by the same
:func:`planned_trajectory`), evaluated at the robot's *plan time* ``τ``. While nothing stops
the robot, ``τ`` advances with the clock and the reference reproduces the planned motion
exactly. A stop point freezes ``τ``:

* **brake**: from the current state, constant deceleration landing exactly on the stop point
  (at most the planned speed at every arc length on the way);
* **halt**: at rest;
* **accel**: after the grant, from the current speed at the acceleration limit, capped by the
  planned speed at every arc length; once it meets the planned speed it *rejoins* the plan at
  the plan time where the plan passes the current arc length (``τ = plan.time_at(s)``), so
  from then on the motion is the planned one delayed by the time lost.

The delay ``t − τ`` is the time a robot lost to zones (waiting plus braking and
re-accelerating); it only grows, and only in stops. Nothing here models motion privately:
the speed the reference may have at an arc length is the plan's speed there (which brakes
before a slower stretch as far as the plan does).
"""

from __future__ import annotations

import bisect
import math

from persimon.errors import InputError
from persimon.motion import SpeedProfile, Trajectory

__all__ = ["ReferenceMotion", "planned_trajectory"]

#: Simulated seconds of plan built at once (extended as the robot goes on).
_CHUNK_S = 600.0


def planned_trajectory(profile: SpeedProfile, start: float, duration: float,
                       t0: float = 0.0) -> Trajectory:
    """The planned motion of one robot: the same constructor ``simulate`` uses."""
    return Trajectory.from_profile(profile, start, duration, t0)


class _Plan:
    """Scalar, monotone-pointer evaluation of a planned trajectory, extended in chunks.

    Knot lists ``T, S`` with, per segment, the speed ``V`` at its start and a constant
    acceleration ``A``: exact for the piecewise-linear trajectory (``A = 0``) and for one
    with quadratic pieces.
    """

    def __init__(self, profile: SpeedProfile, start: float, t0: float) -> None:
        self.profile = profile
        self.T: list[float] = []
        self.S: list[float] = []
        self.V: list[float] = []
        self.A: list[float] = []
        self._k = 0
        self._add(planned_trajectory(profile, start, _CHUNK_S, t0))

    def _add(self, tr: Trajectory) -> None:
        t, s = [float(x) for x in tr.t], [float(x) for x in tr.s]
        v_knots = getattr(tr, "v", None)
        a_seg = getattr(tr, "a", None)
        if self.T:
            t, s = t[1:], s[1:]
            prev_t, prev_s = self.T[-1], self.S[-1]
        else:
            prev_t, prev_s = t[0], s[0]
            t, s = t[1:], s[1:]
            self.T.append(prev_t)
            self.S.append(prev_s)
        for i, (tb, sb) in enumerate(zip(t, s, strict=True)):
            if v_knots is not None and a_seg is not None:
                self.V.append(float(v_knots[i]))
                self.A.append(float(a_seg[i]))
            else:
                self.V.append((sb - prev_s) / (tb - prev_t))
                self.A.append(0.0)
            self.T.append(tb)
            self.S.append(sb)
            prev_t, prev_s = tb, sb

    def _extend(self) -> None:
        self._add(planned_trajectory(self.profile, self.S[-1], _CHUNK_S, self.T[-1]))

    def _segment_t(self, tau: float) -> int:
        while tau >= self.T[-1]:
            self._extend()
        k = self._k
        if not (self.T[k] <= tau < self.T[k + 1]):
            k = max(0, bisect.bisect_right(self.T, tau) - 1)
            self._k = k
        return k

    def _segment_s(self, s: float) -> int:
        while s >= self.S[-1]:
            self._extend()
        return max(0, bisect.bisect_right(self.S, s) - 1)

    def state(self, tau: float) -> tuple[float, float, float]:
        """Arc length (m), speed (m/s) and acceleration (m/s²) at plan time ``tau``."""
        k = self._segment_t(tau)
        d = tau - self.T[k]
        v0, a = self.V[k], self.A[k]
        if a == 0.0:
            # The same interpolation as Trajectory.position (no accumulated rounding).
            frac = d / (self.T[k + 1] - self.T[k])
            return self.S[k] + frac * (self.S[k + 1] - self.S[k]), v0, 0.0
        return self.S[k] + v0 * d + 0.5 * a * d * d, v0 + a * d, a

    def speed_at(self, s: float) -> float:
        """Planned speed (m/s) at unwrapped arc length ``s``: the lower one at a knot."""
        k = self._segment_s(s)
        v0, a = self.V[k], self.A[k]
        v = math.sqrt(max(0.0, v0 * v0 + 2.0 * a * (s - self.S[k])))
        if k > 0 and s == self.S[k]:
            vp, ap = self.V[k - 1], self.A[k - 1]
            d = self.T[k] - self.T[k - 1]
            v = min(v, vp + ap * d)
        return v

    def time_at(self, s: float) -> float:
        """Plan time (s) at which the plan reaches unwrapped arc length ``s``."""
        k = self._segment_s(s)
        v0, a, ds = self.V[k], self.A[k], s - self.S[k]
        if a == 0.0:
            return self.T[k] + ds / v0 if v0 > 0 else self.T[k]
        root = math.sqrt(max(0.0, v0 * v0 + 2.0 * a * ds))
        # 2 ds / (v0 + root): the stable form of (root − v0) / a (no cancellation as a → 0).
        den = v0 + root
        return self.T[k] + (2.0 * ds / den if den > 0 else 0.0)


class ReferenceMotion:
    """The reference ``s(t)`` of one agent: the planned trajectory with smooth stops.

    Modes ``follow`` (the plan at plan time ``τ``), ``brake``, ``halt``, ``accel`` (module
    docstring).

    Parameters
    ----------
    profile : SpeedProfile
        The robot's speed controller; the plan is :func:`planned_trajectory` of it.
    start : float
        Unwrapped arc length (m) at time ``t0``.
    deceleration : float
        Braking limit (m/s²).
    acceleration : float, optional
        Restart limit (m/s²); default ``deceleration``.
    t0 : float
        Simulated time (s) of ``start`` on the plan.
    at_rest : bool
        Start at rest (a restart after a crash) and accelerate onto the plan.

    Examples
    --------
    >>> ref = ReferenceMotion(SpeedProfile.constant(10.0, 1.0), 0.0, 2.0)
    >>> ref.brake_to(ref.s + 1.0)    # 1 m ahead: decelerates at 0.5 m/s² onto it
    >>> for _ in range(300):
    ...     ref.advance(0.01)
    >>> ref.mode, round(ref.s, 9), round(ref.delay, 6)    # 2 s braking for 1 m: 1 s lost
    ('halt', 1.0, 2.0)
    """

    def __init__(self, profile: SpeedProfile, start: float, deceleration: float,
                 acceleration: float | None = None, *, t0: float = 0.0,
                 at_rest: bool = False) -> None:
        self.a = float(deceleration)
        self.a_up = self.a if acceleration is None else float(acceleration)
        for name, value in (("deceleration", self.a), ("acceleration", self.a_up)):
            if not (math.isfinite(value) and value > 0):
                msg = f"reference {name} must be a finite number > 0 m/s² (got {value})"
                raise InputError(msg)
        self.plan = _Plan(profile, float(start), float(t0))
        self.t = self.tau = float(t0)
        self.s, self.sdot, self.sddot = self.plan.state(self.tau)
        self.mode = "follow"
        self.target: float | None = None
        if at_rest:
            self.sdot = self.sddot = 0.0
            self.mode = "halt"
            self.release()

    @property
    def delay(self) -> float:
        """Time lost to stops so far (s): simulated time minus the plan's time at ``s``."""
        if self.mode == "follow":
            return self.t - self.tau
        return self.t - self.plan.time_at(self.s)

    def speed_limit(self, s: float) -> float:
        """The planned speed (m/s) at unwrapped arc length ``s``."""
        return self.plan.speed_at(s)

    def braking_distance(self) -> float:
        """Distance (m) to rest from the current speed at the braking limit."""
        return self.sdot * self.sdot / (2.0 * self.a)

    def brake_to(self, target: float) -> None:
        """Come to rest at unwrapped ``target`` (m), harder than the limit if too close."""
        if self.mode in ("brake", "halt") and self.target == target:
            return
        self.target = target
        if target <= self.s or self.sdot == 0.0:
            self.mode, self.sdot, self.sddot = "halt", 0.0, 0.0
            return
        self.mode = "brake"

    def release(self) -> None:
        """Resume the plan (accelerating at the limit from the current speed)."""
        self.target = None
        if self.mode in ("brake", "halt"):
            self.mode = "accel"

    def advance(self, dt: float) -> None:
        """Advance the reference by ``dt`` simulated seconds."""
        self.t += dt
        if self.mode == "follow":
            self.tau += dt
            self.s, self.sdot, self.sddot = self.plan.state(self.tau)
            return
        if self.mode == "halt":
            self.sdot = self.sddot = 0.0
            return
        if self.mode == "brake":
            assert self.target is not None
            remaining = self.target - self.s
            if remaining <= 1e-12:
                self.s, self.mode, self.sdot, self.sddot = self.target, "halt", 0.0, 0.0
                return
            # v² = 2 a_eff d: the deceleration that lands exactly on the target.
            a_eff = self.sdot * self.sdot / (2.0 * remaining)
            new = self.sdot - a_eff * dt
            if new <= 0.0:
                self.s, self.mode, self.sdot, self.sddot = self.target, "halt", 0.0, 0.0
                return
            new = min(new, self.speed_limit(self.s + self.sdot * dt))
            self.s = min(self.target, self.s + 0.5 * (self.sdot + new) * dt)
            self.sddot = (new - self.sdot) / dt
            self.sdot = new
            return
        # accel: at the limit, never above the plan's speed where the step ends.
        cand = self.sdot + self.a_up * dt
        s_cand = self.s + 0.5 * (self.sdot + cand) * dt
        cap = min(self.speed_limit(self.s), self.speed_limit(s_cand))
        new = min(cand, cap)
        s_new = self.s + 0.5 * (self.sdot + new) * dt
        if new >= self.speed_limit(s_new) - 1e-12:
            # Caught up with the plan's speed: rejoin the plan where it passes s_new.
            self.tau = self.plan.time_at(s_new)
            self.mode = "follow"
            self.s, self.sdot, self.sddot = self.plan.state(self.tau)
            return
        self.sddot = (new - self.sdot) / dt
        self.s, self.sdot = s_new, new
