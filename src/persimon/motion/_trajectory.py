"""Trajectories ``s(t)``: unwrapped arc length, constant acceleration between knots."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import frozen, unique
from persimon.errors import InputError
from persimon.motion import _pieces
from persimon.motion._drivable import DrivableProfile
from persimon.motion._profile import SpeedProfile

__all__ = ["Trajectory"]

FloatArray = NDArray[np.float64]

#: Relative tolerance of the knot relations ``s_{k+1} = s_k + v_k Δ + a_k Δ²/2``: a few
#: thousand roundings of float64 sums at the scale of the largest arc length.
KNOT_RTOL = 1e-9


@dataclass(frozen=True, eq=False, init=False)
class Trajectory:
    """Motion of one robot along its closed path: unwrapped arc length ``s(t)``.

    Between knots ``t_k < t_{k+1}`` the acceleration is constant:
    ``s(t) = s_k + v_k τ + a_k τ² / 2`` with ``τ = t - t_k``, so ``v`` is the speed just
    after knot ``k`` and ``a`` the acceleration on ``[t_k, t_{k+1})``. Where acceleration is
    limited the speed is continuous (``v_{k+1} = v_k + a_k Δ``); without limits ``a = 0``
    and ``v`` may jump at knots (piecewise-linear ``s(t)``). A stop is a piece with
    ``v = a = 0``. ``s mod length`` is the position on the path.

    Parameters
    ----------
    t : array_like, shape (K,)
        Knot times in seconds, strictly increasing, K >= 2.
    s : array_like, shape (K,)
        Unwrapped arc length at the knots in metres, non-decreasing.
    length : float
        Path length ``L`` in metres (> 0).
    v, a : array_like, shape (K,), optional
        Speed just after each knot (m/s, >= 0) and acceleration on the piece after it
        (m/s²; ``a[-1]`` is 0, ``v[-1]`` the final speed). Both or neither; without them
        ``v = Δs / Δt`` and ``a = 0``.

    Examples
    --------
    >>> p = SpeedProfile([0.0, 1.0, 3.0], [0.5, 2.0])     # 2 s on cell 0, 1 s on cell 1
    >>> tr = Trajectory.from_profile(p, start=0.0, duration=6.0)
    >>> tr.t.tolist(), tr.s.tolist(), tr.v.tolist()
    ([0.0, 2.0, 3.0, 5.0, 6.0], [0.0, 1.0, 3.0, 4.0, 6.0], [0.5, 2.0, 0.5, 2.0, 2.0])
    >>> float(tr.position(2.5)), float(tr.time_at(4.0))
    (2.0, 5.0)
    >>> stopped = tr.with_stops([(1.0, 10.0)])            # wait 10 s at s = 1 m
    >>> stopped.t.tolist(), stopped.s.tolist()
    ([0.0, 2.0, 12.0, 13.0, 15.0, 16.0], [0.0, 1.0, 1.0, 3.0, 4.0, 6.0])
    >>> ramp = Trajectory([0.0, 2.0], [0.0, 2.0], 10.0, v=[0.0, 2.0], a=[1.0, 0.0])
    >>> float(ramp.position(1.0)), float(ramp.time_at(0.5)), float(ramp.speed_at(1.5))
    (0.5, 1.0, 1.5)
    """

    t: FloatArray
    s: FloatArray
    length: float
    v: FloatArray
    a: FloatArray

    def __init__(
        self,
        t: ArrayLike,
        s: ArrayLike,
        length: float,
        v: ArrayLike | None = None,
        a: ArrayLike | None = None,
    ) -> None:
        tt = np.array(t, dtype=np.float64)
        ss = np.array(s, dtype=np.float64)
        L = float(length)
        _check_knots(tt, ss, L)
        if (v is None) != (a is None):
            msg = "a trajectory needs both v and a or neither (got only one)"
            raise InputError(msg)
        if v is None or a is None:
            vv = np.diff(ss) / np.diff(tt)
            vv = np.append(vv, vv[-1])
            aa = np.zeros_like(tt)
        else:
            vv = np.array(v, dtype=np.float64)
            aa = np.array(a, dtype=np.float64)
            _check_motion(tt, ss, vv, aa)
        object.__setattr__(self, "t", frozen(tt))
        object.__setattr__(self, "s", frozen(ss))
        object.__setattr__(self, "length", L)
        object.__setattr__(self, "v", frozen(vv))
        object.__setattr__(self, "a", frozen(aa))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_profile(
        cls,
        profile: SpeedProfile | DrivableProfile,
        start: float,
        duration: float,
        t0: float = 0.0,
        *,
        from_rest: bool = False,
    ) -> Trajectory:
        """The exact trajectory of the profile's motion from arc length ``start`` at ``t0``.

        A :class:`SpeedProfile` is driven with jumps at its breakpoints; a
        :class:`DrivableProfile` with its constant-acceleration ramps. At ``t0`` the robot
        is already in its periodic motion, at the profile's speed at ``start``; with
        ``from_rest=True`` it starts at rest and accelerates at ``max_accel`` (per cell)
        until it meets the periodic motion. Knots sit at both ends and at every piece
        boundary, so the result is exact.

        Parameters
        ----------
        profile : SpeedProfile or DrivableProfile
            The speed controller.
        start : float
            Arc length at ``t0`` in metres (unwrapped values are kept as given).
        duration : float
            Length of the trajectory in seconds (> 0).
        t0 : float
            Start time in seconds.
        from_rest : bool
            Start at rest and ramp up within the limits.
        """
        duration = float(duration)
        start = float(start)
        if not (np.isfinite(duration) and duration > 0):
            msg = f"duration must be a time > 0 s (got {duration})"
            raise InputError(msg)
        if not np.isfinite(start):
            msg = f"start must be a finite arc length in metres (got {start})"
            raise InputError(msg)
        drv = profile if isinstance(profile, DrivableProfile) else DrivableProfile(profile)
        if from_rest:
            ramp = _pieces.ramp_from_rest(drv, start)
            if ramp is not None:
                rt, rs, rv, ra = ramp
                rt = rt + float(t0)
                if rt[-1] >= float(t0) + duration:
                    part = cls(rt, rs, drv.length, rv, ra)
                    if rt[-1] == float(t0) + duration:
                        return part
                    return part.split_at(float(t0) + duration)[0]
                head = cls(rt, rs, drv.length, rv, ra)
                tail = cls.from_profile(drv, rs[-1], float(t0) + duration - rt[-1], rt[-1])
                return cls.concatenate([head, tail])
        t, s, v, a = _pieces.periodic_knots(drv, start, duration, float(t0))
        return cls(t, s, drv.length, v, a)

    @classmethod
    def from_samples(
        cls,
        t: ArrayLike,
        s: ArrayLike,
        length: float,
        v: ArrayLike | None = None,
        a: ArrayLike | None = None,
    ) -> Trajectory:
        """A trajectory recorded elsewhere: times (s), unwrapped arc lengths (m), optional v, a.

        Use :func:`project_onto_path` to turn recorded poses ``(x, y)`` into unwrapped ``s``.
        """
        return cls(t, s, length, v, a)

    # ------------------------------------------------------------------ properties
    @property
    def t0(self) -> float:
        """First knot time in seconds."""
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        """Last knot time in seconds."""
        return float(self.t[-1])

    @property
    def duration(self) -> float:
        """``t_end - t0`` in seconds."""
        return float(self.t[-1] - self.t[0])

    @property
    def speed(self) -> FloatArray:
        """Mean speed between consecutive knots in m/s, shape (K - 1,) (0 while stopped)."""
        return np.diff(self.s) / np.diff(self.t)

    @property
    def end_speeds(self) -> FloatArray:
        """Speed just before each knot ``k + 1``, ``v_k + a_k Δ_k`` in m/s, shape (K - 1,)."""
        return np.maximum(self.v[:-1] + self.a[:-1] * np.diff(self.t), 0.0)

    @property
    def speed_jumps(self) -> FloatArray:
        """``v_{k+1} - (v_k + a_k Δ_k)`` in m/s, shape (K - 1,): 0 where speed is continuous."""
        return self.v[1:] - self.end_speeds

    @property
    def peak_accel(self) -> float:
        """Largest acceleration on any piece in m/s² (0 without ramps)."""
        return float(max(0.0, np.max(self.a[:-1])))

    @property
    def peak_decel(self) -> float:
        """Largest braking deceleration on any piece in m/s² (0 without ramps)."""
        return float(max(0.0, -np.min(self.a[:-1])))

    # ------------------------------------------------------------------ queries
    def _check_times(self, t: FloatArray) -> None:
        if t.size and (np.min(t) < self.t[0] or np.max(t) > self.t[-1]):
            msg = (
                f"time outside the trajectory [{self.t[0]}, {self.t[-1]}] s "
                f"(got {np.min(t)} .. {np.max(t)} s)"
            )
            raise InputError(msg)

    def _piece(self, t: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)
        return k, t - self.t[k]

    def position(self, t: ArrayLike) -> FloatArray:
        """Unwrapped arc length (m) at times ``t`` (s) within ``[t0, t_end]``; broadcasts."""
        ta = np.asarray(t, dtype=np.float64)
        self._check_times(ta)
        k, tau = self._piece(ta)
        out = self.s[k] + tau * (self.v[k] + 0.5 * self.a[k] * tau)
        return np.asarray(np.clip(out, self.s[k], self.s[k + 1]), dtype=np.float64)

    def speed_at(self, t: ArrayLike) -> FloatArray:
        """Speed (m/s) at times ``t`` (s); the value just after ``t`` at a knot."""
        ta = np.asarray(t, dtype=np.float64)
        self._check_times(ta)
        k, tau = self._piece(ta)
        out = np.where(ta >= self.t[-1], self.v[-1], self.v[k] + self.a[k] * tau)
        return np.asarray(np.maximum(out, 0.0), dtype=np.float64)

    def accel_at(self, t: ArrayLike) -> FloatArray:
        """Acceleration (m/s²) at times ``t`` (s); the value on the piece after ``t``."""
        ta = np.asarray(t, dtype=np.float64)
        self._check_times(ta)
        k, _ = self._piece(ta)
        return np.asarray(np.where(ta >= self.t[-1], 0.0, self.a[k]), dtype=np.float64)

    def time_at(self, s: ArrayLike) -> FloatArray:
        """First time (s) at which the robot reaches unwrapped arc length ``s`` (m).

        Exact inverse of the piecewise-quadratic ``s(t)``; values already passed at ``t0``
        give ``t0`` and values never reached give ``+inf``.
        """
        sa = np.asarray(s, dtype=np.float64)
        i = np.searchsorted(self.s, sa, side="left")
        return self._invert(sa, i, before=self.t[0], after=np.inf)

    def last_time_at(self, s: ArrayLike) -> FloatArray:
        """Last time (s) at which ``s(t) <= s``: the robot leaves arc length ``s`` (m).

        While the robot is stopped at ``s`` it has not left it. Values never exceeded give
        ``t_end``; values below ``s(t0)`` give ``-inf``.
        """
        sa = np.asarray(s, dtype=np.float64)
        i = np.searchsorted(self.s, sa, side="right")
        return self._invert(sa, i, before=-np.inf, after=self.t[-1])

    def _invert(
        self, q: FloatArray, i: NDArray[np.intp], *, before: float, after: float
    ) -> FloatArray:
        K = self.t.size
        k = np.clip(i - 1, 0, K - 2)
        tau = _pieces.time_to_cover(q - self.s[k], self.v[k], self.a[k])
        tau = np.clip(tau, 0.0, self.t[k + 1] - self.t[k])
        out = self.t[k] + tau
        out = np.where(i <= 0, before, out)
        out = np.where(i >= K, after, out)
        return np.asarray(out, dtype=np.float64)

    # ------------------------------------------------------------------ editing
    def with_stops(
        self,
        stops: Iterable[Sequence[float]],
        *,
        at: Literal["s", "t"] = "s",
        max_decel: float | None = None,
        max_accel: float | None = None,
    ) -> Trajectory:
        """Insert stops: the robot waits, and everything after it is delayed.

        Without limits the stop is instant (speed jumps to 0 and back). With ``max_decel``
        the robot brakes at that deceleration so that it comes to rest exactly at the stop
        point (a ramp before it, ``v² <= 2 d (s* - s)``), and with ``max_accel`` it
        re-accelerates after the wait (``v² <= 2 a (s - s*)``) until it meets its former
        motion; the time lost on the ramps is added to the delay.

        Parameters
        ----------
        stops : iterable of (where, duration)
            ``where`` is an unwrapped arc length in metres (``at="s"``: the robot stops when
            it first reaches it) or a time in seconds on THIS trajectory (``at="t"``: without
            ``max_decel`` it stops at ``s(t)``, with it it starts braking at ``t`` and stops
            at ``s(t) + v(t)² / (2 max_decel)``); ``duration`` >= 0 seconds. Locations refer
            to the trajectory before any stop is inserted, so the order does not matter.
        at : {"s", "t"}
            How ``where`` is given.
        max_decel, max_accel : float, optional
            Braking and re-acceleration limits in m/s² (> 0); ``None``: instant.
        """
        arr = np.asarray(list(stops), dtype=np.float64).reshape(-1, 2)
        if arr.size == 0:
            return self
        where, dur = arr[:, 0], arr[:, 1]
        if not np.all(np.isfinite(arr)) or np.any(dur < 0):
            msg = "stops must be finite (where, duration) pairs with duration >= 0 s"
            raise InputError(msg)
        dec = _limit(max_decel, "max_decel")
        acc = _limit(max_accel, "max_accel")
        if at == "s":
            ts = self.time_at(where)
            if np.any(~np.isfinite(ts)):
                k = int(np.flatnonzero(~np.isfinite(ts))[0])
                msg = (
                    f"stops[{k}] at s = {where[k]} m is never reached "
                    f"(trajectory ends at s = {self.s[-1]} m)"
                )
                raise InputError(msg)
            qs = where
        elif at == "t":
            ts = where
            self._check_times(ts)
            qs = self.position(ts)
            if np.isfinite(dec):
                qs = qs + self.speed_at(ts) ** 2 / (2.0 * dec)
        else:
            msg = f"at must be 's' or 't' (got {at!r})"
            raise InputError(msg)
        if np.isfinite(dec) or np.isfinite(acc):
            t, s, v, a = self.t, self.s, self.v, self.a
            for m in np.argsort(qs, kind="stable")[::-1]:
                t, s, v, a = _pieces.brake_and_wait(
                    t, s, v, a, float(qs[m]), float(dur[m]), dec, acc, index=int(m)
                )
            return Trajectory(t, s, self.length, v, a)
        t, s, v, a = _pieces.insert_knots(self.t, self.s, self.v, self.a, ts)
        idx = np.searchsorted(t, ts)
        uidx, inv = np.unique(idx, return_inverse=True)
        d = np.bincount(inv, dur)
        uidx, d = uidx[d > 0], d[d > 0]
        mark = np.zeros(t.size)
        mark[uidx] = d
        # Each knot is delayed by the stops strictly before it (an exclusive sum: adding
        # and subtracting its own stop would round a tiny time away).
        shifted = t + np.concatenate(([0.0], np.cumsum(mark)[:-1]))
        t_new = np.insert(shifted, uidx + 1, shifted[uidx] + d)
        s_new = np.insert(s, uidx + 1, s[uidx])
        v_stop, a_stop = v.copy(), a.copy()
        v_stop[uidx], a_stop[uidx] = 0.0, 0.0
        v_new = np.insert(v_stop, uidx + 1, v[uidx])
        a_new = np.insert(a_stop, uidx + 1, a[uidx])
        # A stop too short to move a float time (d below the spacing of t) is no stop: keep
        # the later of two equal times, which carries the motion on.
        keep = np.concatenate((np.diff(t_new) > 0, [True]))
        return Trajectory(t_new[keep], s_new[keep], self.length, v_new[keep], a_new[keep])

    def split_at(self, t: float) -> tuple[Trajectory, Trajectory]:
        """The parts before and after time ``t`` (strictly inside); both contain ``t``."""
        t = float(t)
        if not (self.t[0] < t < self.t[-1]):
            msg = f"split time must lie strictly inside [{self.t[0]}, {self.t[-1]}] s (got {t})"
            raise InputError(msg)
        tt, ss, vv, aa = _pieces.insert_knots(self.t, self.s, self.v, self.a, np.array([t]))
        i = int(np.searchsorted(tt, t))
        v_end = float(self.speed_at(t))
        before = Trajectory(
            tt[: i + 1], ss[: i + 1], self.length, np.append(vv[:i], v_end), np.append(aa[:i], 0.0)
        )
        after = Trajectory(tt[i:], ss[i:], self.length, vv[i:], aa[i:])
        return before, after

    @classmethod
    def concatenate(cls, parts: Sequence[Trajectory], *, tol: float = 1e-9) -> Trajectory:
        """Join consecutive trajectories; each must start where and when the previous ended.

        ``tol`` is the allowed relative mismatch of the joining time and arc length. At a
        joint the knot (and its ``v``, ``a``) of the later part is kept.
        """
        if not parts:
            msg = "concatenate needs at least one trajectory (got none)"
            raise InputError(msg)
        L = parts[0].length
        cols: list[list[FloatArray]] = [[], [], [], []]
        for k in range(1, len(parts)):
            prev, nxt = parts[k - 1], parts[k]
            scale = max(1.0, abs(prev.t_end), abs(float(prev.s[-1])), L)
            if (
                abs(nxt.length - L) > tol * L
                or abs(nxt.t0 - prev.t_end) > tol * scale
                or abs(float(nxt.s[0] - prev.s[-1])) > tol * scale
            ):
                msg = (
                    f"parts[{k}] does not continue parts[{k - 1}]: it starts at "
                    f"t = {nxt.t0} s, s = {nxt.s[0]} m, length {nxt.length} m; expected "
                    f"t = {prev.t_end} s, s = {prev.s[-1]} m, length {L} m"
                )
                raise InputError(msg)
        for k, p in enumerate(parts):
            end = None if k == len(parts) - 1 else -1
            for col, arr in zip(cols, (p.t, p.s, p.v, p.a), strict=True):
                col.append(arr[:end])
        t, s, v, a = merge_tiny_pieces(*(np.concatenate(c) for c in cols))
        return cls(t, np.maximum.accumulate(s), L, v, a)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready form ``{"t", "s", "v", "a": [...], "length": L}``."""
        return {
            "t": self.t.tolist(),
            "s": self.s.tolist(),
            "v": self.v.tolist(),
            "a": self.a.tolist(),
            "length": self.length,
        }


def merge_tiny_pieces(
    t: FloatArray, s: FloatArray, v: FloatArray, a: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Knots without pieces a few ulps long (``Δt <= 1e-12 max(1, |t|)``).

    Such a piece appears where a part ends, to rounding, at one of its own knots; its
    acceleration is noise over ~0 s. Its earlier knot goes (the piece before absorbs it, off
    by ``v Δt`` ~ 1e-15 m) and the later one carries the motion on; at the first knot the
    later knot's speed and acceleration move into it.
    """
    scale = max(1.0, float(np.max(np.abs(t))))
    tiny = np.flatnonzero(np.diff(t) <= 1e-12 * scale)
    if tiny.size == 0 or t.size <= 2:
        return t, s, v, a
    v, a = v.copy(), a.copy()
    if tiny[0] == 0:
        v[0], a[0] = v[1], a[1]
    drop = np.where(tiny == 0, 1, tiny)
    drop = unique(drop[drop < t.size - 1])
    return tuple(np.delete(x, drop) for x in (t, s, v, a))  # type: ignore[return-value]


def _limit(value: float | None, name: str) -> float:
    if value is None:
        return float(np.inf)
    x = float(value)
    if not x > 0:
        msg = f"{name} must be an acceleration > 0 m/s^2 (got {value})"
        raise InputError(msg)
    return x


def _check_knots(t: FloatArray, s: FloatArray, L: float) -> None:
    if t.ndim != 1 or t.size < 2 or s.shape != t.shape:
        msg = (
            "a trajectory needs t and s of equal shape (K,) with K >= 2 knots "
            f"(got t {t.shape}, s {s.shape})"
        )
        raise InputError(msg)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(s))):
        msg = "trajectory t and s must be finite (got NaN or infinity)"
        raise InputError(msg)
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        msg = (
            f"trajectory times must increase strictly (t[{k}] = {t[k]} s, "
            f"t[{k + 1}] = {t[k + 1]} s); drop repeated samples"
        )
        raise InputError(msg)
    ds = np.diff(s)
    if np.any(ds < 0):
        k = int(np.flatnonzero(ds < 0)[0])
        msg = (
            f"trajectory arc length must not decrease (s[{k}] = {s[k]} m, "
            f"s[{k + 1}] = {s[k + 1]} m); robots only move forward, unwrap s across laps"
        )
        raise InputError(msg)
    if not (np.isfinite(L) and L > 0):
        msg = f"trajectory length must be a path length > 0 m (got {L})"
        raise InputError(msg)


def _check_motion(t: FloatArray, s: FloatArray, v: FloatArray, a: FloatArray) -> None:
    if v.shape != t.shape or a.shape != t.shape:
        msg = f"trajectory v and a need one value per knot ({t.size}) (got {v.shape}, {a.shape})"
        raise InputError(msg)
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(a))):
        msg = "trajectory v and a must be finite (got NaN or infinity)"
        raise InputError(msg)
    dt = np.diff(t)
    scale = max(1.0, float(np.max(np.abs(s))))
    vscale = max(1.0, float(np.max(np.abs(v))))
    end = v[:-1] + a[:-1] * dt
    if np.any(v < -KNOT_RTOL * vscale) or np.any(end < -KNOT_RTOL * vscale):
        k = int(np.flatnonzero((v[:-1] < -KNOT_RTOL * vscale) | (end < -KNOT_RTOL * vscale))[0])
        msg = (
            f"trajectory speed must stay >= 0 m/s on every piece (piece {k}: v = {v[k]} m/s, "
            f"a = {a[k]} m/s^2 for {dt[k]} s ends at {end[k]} m/s)"
        )
        raise InputError(msg)
    err = s[:-1] + dt * (v[:-1] + 0.5 * a[:-1] * dt) - s[1:]
    if np.any(np.abs(err) > KNOT_RTOL * scale):
        k = int(np.argmax(np.abs(err)))
        msg = (
            f"trajectory knots must satisfy s[k+1] = s[k] + v[k] dt + a[k] dt^2 / 2 "
            f"(off by {err[k]:.3g} m at k = {k}, tolerance {KNOT_RTOL * scale:.3g} m)"
        )
        raise InputError(msg)
