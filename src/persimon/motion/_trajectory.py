"""Trajectories ``s(t)``: piecewise-linear unwrapped arc length against time."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import frozen
from persimon.errors import InputError
from persimon.motion._profile import SpeedProfile

__all__ = ["Trajectory", "project_onto_path"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Motion of one robot along its closed path: unwrapped arc length ``s(t)``.

    ``s`` is linear between consecutive knots; the speed between knots is ``Δs / Δt``, and a
    stop is two knots with equal ``s``. ``s mod length`` is the position on the path.

    Parameters
    ----------
    t : array_like, shape (K,)
        Knot times in seconds, strictly increasing, K >= 2.
    s : array_like, shape (K,)
        Unwrapped arc length at the knots in metres, non-decreasing.
    length : float
        Path length ``L`` in metres (> 0).

    Examples
    --------
    >>> p = SpeedProfile([0.0, 1.0, 3.0], [0.5, 2.0])     # 2 s on cell 0, 1 s on cell 1
    >>> tr = Trajectory.from_profile(p, start=0.0, duration=6.0)
    >>> tr.t.tolist(), tr.s.tolist()
    ([0.0, 2.0, 3.0, 5.0, 6.0], [0.0, 1.0, 3.0, 4.0, 6.0])
    >>> float(tr.position(2.5)), float(tr.time_at(4.0))
    (2.0, 5.0)
    >>> stopped = tr.with_stops([(1.0, 10.0)])            # wait 10 s at s = 1 m
    >>> stopped.t.tolist(), stopped.s.tolist()
    ([0.0, 2.0, 12.0, 13.0, 15.0, 16.0], [0.0, 1.0, 1.0, 3.0, 4.0, 6.0])
    """

    t: FloatArray
    s: FloatArray
    length: float

    def __post_init__(self) -> None:
        t = frozen(self.t)
        s = frozen(self.s)
        L = float(self.length)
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
            msg = f"trajectory length must be a path length > 0 m (got {self.length})"
            raise InputError(msg)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "s", s)
        object.__setattr__(self, "length", L)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_profile(
        cls, profile: SpeedProfile, start: float, duration: float, t0: float = 0.0
    ) -> Trajectory:
        """The exact trajectory of ``ds/dt = v(s)`` from arc length ``start`` at time ``t0``.

        Knots sit at both ends and at every crossing of a cell boundary, so the result is
        exact (the speed is constant between knots).

        Parameters
        ----------
        profile : SpeedProfile
            The speed controller.
        start : float
            Arc length at ``t0`` in metres (unwrapped values are kept as given).
        duration : float
            Length of the trajectory in seconds (> 0).
        t0 : float
            Start time in seconds.
        """
        duration = float(duration)
        start = float(start)
        if not (np.isfinite(duration) and duration > 0):
            msg = f"duration must be a time > 0 s (got {duration})"
            raise InputError(msg)
        if not np.isfinite(start):
            msg = f"start must be a finite arc length in metres (got {start})"
            raise InputError(msg)
        L = profile.length
        T = profile.period
        b = profile.breakpoints
        cum = np.concatenate(([0.0], np.cumsum(profile.cell_times)))
        tau0 = float(profile.time_to(start))
        tau1 = tau0 + duration
        # Breakpoint crossings: cell boundary j of lap k is reached at k*T + cum[j]
        # (time measured from arc length 0), so knot times are exact multiples of the
        # profile's own cell times rather than accumulated sums.
        k_lo = int(np.floor(tau0 / T))
        k_hi = int(np.floor(tau1 / T))
        laps = np.arange(k_lo, k_hi + 1, dtype=np.float64)
        J = b.size - 1
        times = (laps[:, None] * T + cum[None, :J]).ravel()
        arcs = (laps[:, None] * L + b[None, :J]).ravel()
        inside = (times > tau0) & (times < tau1)
        times = times[inside]
        arcs = arcs[inside]
        s_end = float(profile.position_after(duration, start))
        t_all = np.concatenate(([0.0], times - tau0, [duration])) + float(t0)
        t_all[0], t_all[-1] = float(t0), float(t0) + duration
        s_all = np.concatenate(([start], arcs, [s_end]))
        # Rounding can make a knot coincide with an end; drop such knots so t increases.
        keep = np.concatenate(([True], np.diff(t_all) > 0))
        keep[-1] = True
        if keep.size > 2 and not (t_all[-1] > t_all[keep][-2]):
            keep[np.flatnonzero(keep)[-2]] = False
        t_all, s_all = t_all[keep], s_all[keep]
        s_all = np.maximum.accumulate(s_all)
        return cls(t_all, s_all, L)

    @classmethod
    def from_samples(cls, t: ArrayLike, s: ArrayLike, length: float) -> Trajectory:
        """A trajectory recorded elsewhere: times (s) and unwrapped arc lengths (m).

        Use :func:`project_onto_path` to turn recorded poses ``(x, y)`` into unwrapped ``s``.
        """
        return cls(np.asarray(t, dtype=np.float64), np.asarray(s, dtype=np.float64), length)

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
        """Speed between consecutive knots in m/s, shape (K - 1,) (0 while stopped)."""
        return np.diff(self.s) / np.diff(self.t)

    # ------------------------------------------------------------------ queries
    def _check_times(self, t: FloatArray) -> None:
        if t.size and (np.min(t) < self.t[0] or np.max(t) > self.t[-1]):
            msg = (
                f"time outside the trajectory [{self.t[0]}, {self.t[-1]}] s "
                f"(got {np.min(t)} .. {np.max(t)} s)"
            )
            raise InputError(msg)

    def position(self, t: ArrayLike) -> FloatArray:
        """Unwrapped arc length (m) at times ``t`` (s) within ``[t0, t_end]``; broadcasts."""
        ta = np.asarray(t, dtype=np.float64)
        self._check_times(ta)
        return np.interp(ta, self.t, self.s)

    def time_at(self, s: ArrayLike) -> FloatArray:
        """First time (s) at which the robot reaches unwrapped arc length ``s`` (m).

        Exact inverse of the piecewise-linear ``s(t)``; values already passed at ``t0``
        give ``t0`` and values never reached give ``+inf``.
        """
        sa = np.asarray(s, dtype=np.float64)
        i = np.searchsorted(self.s, sa, side="left")
        return _interp_segment(self.t, self.s, sa, i, before=self.t[0], after=np.inf)

    def last_time_at(self, s: ArrayLike) -> FloatArray:
        """Last time (s) at which ``s(t) <= s``: the robot leaves arc length ``s`` (m).

        While the robot is stopped at ``s`` it has not left it. Values never exceeded give
        ``t_end``; values below ``s(t0)`` give ``-inf``.
        """
        sa = np.asarray(s, dtype=np.float64)
        i = np.searchsorted(self.s, sa, side="right")
        return _interp_segment(self.t, self.s, sa, i, before=-np.inf, after=self.t[-1])

    # ------------------------------------------------------------------ editing
    def with_stops(
        self, stops: Iterable[Sequence[float]], *, at: Literal["s", "t"] = "s"
    ) -> Trajectory:
        """Insert stops: a flat stretch of ``s`` and a delay of everything after it.

        Parameters
        ----------
        stops : iterable of (where, duration)
            ``where`` is an unwrapped arc length in metres (``at="s"``: the robot stops when
            it first reaches it) or a time in seconds on THIS trajectory (``at="t"``);
            ``duration`` >= 0 seconds. Locations refer to the trajectory before any of the
            stops are inserted, so the order of the list does not matter.
        at : {"s", "t"}
            How ``where`` is given.
        """
        arr = np.asarray(list(stops), dtype=np.float64).reshape(-1, 2)
        if arr.size == 0:
            return self
        where, dur = arr[:, 0], arr[:, 1]
        if not np.all(np.isfinite(arr)) or np.any(dur < 0):
            msg = "stops must be finite (where, duration) pairs with duration >= 0 s"
            raise InputError(msg)
        if at == "s":
            ts = self.time_at(where)
            if np.any(~np.isfinite(ts)):
                k = int(np.flatnonzero(~np.isfinite(ts))[0])
                msg = (
                    f"stops[{k}] at s = {where[k]} m is never reached "
                    f"(trajectory ends at s = {self.s[-1]} m)"
                )
                raise InputError(msg)
        elif at == "t":
            ts = where
            self._check_times(ts)
        else:
            msg = f"at must be 's' or 't' (got {at!r})"
            raise InputError(msg)
        order = np.argsort(ts, kind="stable")
        ts, dur = ts[order], dur[order]
        ss = np.interp(ts, self.t, self.s)
        shift = np.concatenate(([0.0], np.cumsum(dur)))
        # An original knot is delayed by every stop strictly before it; a stop at the
        # same time as a knot starts at that knot.
        k_shift = shift[np.searchsorted(ts, self.t, side="left")]
        t_new = np.concatenate((self.t + k_shift, ts + shift[:-1], ts + shift[1:]))
        s_new = np.concatenate((self.s, ss, ss))
        order = np.lexsort((s_new, t_new))
        t_new, s_new = t_new[order], s_new[order]
        keep = np.concatenate(([True], np.diff(t_new) > 0))
        return Trajectory(t_new[keep], np.maximum.accumulate(s_new[keep]), self.length)

    def split_at(self, t: float) -> tuple[Trajectory, Trajectory]:
        """The parts before and after time ``t`` (strictly inside); both contain ``t``."""
        t = float(t)
        if not (self.t[0] < t < self.t[-1]):
            msg = f"split time must lie strictly inside [{self.t[0]}, {self.t[-1]}] s (got {t})"
            raise InputError(msg)
        st = float(np.interp(t, self.t, self.s))
        i = int(np.searchsorted(self.t, t, side="left"))
        j = int(np.searchsorted(self.t, t, side="right"))
        before = Trajectory(
            np.concatenate((self.t[:i], [t])), np.concatenate((self.s[:i], [st])), self.length
        )
        after = Trajectory(
            np.concatenate(([t], self.t[j:])), np.concatenate(([st], self.s[j:])), self.length
        )
        return before, after

    @classmethod
    def concatenate(cls, parts: Sequence[Trajectory], *, tol: float = 1e-9) -> Trajectory:
        """Join consecutive trajectories; each must start where and when the previous ended.

        ``tol`` is the allowed relative mismatch of the joining time and arc length.
        """
        if not parts:
            msg = "concatenate needs at least one trajectory (got none)"
            raise InputError(msg)
        L = parts[0].length
        ts, ss = [parts[0].t], [parts[0].s]
        for k in range(1, len(parts)):
            a, b = parts[k - 1], parts[k]
            scale = max(1.0, abs(a.t_end), abs(float(a.s[-1])), L)
            if (
                abs(b.length - L) > tol * L
                or abs(b.t0 - a.t_end) > tol * scale
                or abs(float(b.s[0] - a.s[-1])) > tol * scale
            ):
                msg = (
                    f"parts[{k}] does not continue parts[{k - 1}]: it starts at "
                    f"t = {b.t0} s, s = {b.s[0]} m, length {b.length} m; expected "
                    f"t = {a.t_end} s, s = {a.s[-1]} m, length {L} m"
                )
                raise InputError(msg)
            ts.append(b.t[1:])
            ss.append(b.s[1:])
        return cls(np.concatenate(ts), np.maximum.accumulate(np.concatenate(ss)), L)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready form ``{"t": [...], "s": [...], "length": L}``."""
        return {"t": self.t.tolist(), "s": self.s.tolist(), "length": self.length}


def _interp_segment(
    t: FloatArray,
    s: FloatArray,
    q: FloatArray,
    i: NDArray[np.intp],
    *,
    before: float,
    after: float,
) -> FloatArray:
    """Linear inverse of ``s(t)`` on segment ``[i-1, i]``; ``before``/``after`` outside."""
    K = t.size
    ic = np.clip(i, 1, K - 1)
    t0, t1 = t[ic - 1], t[ic]
    s0, s1 = s[ic - 1], s[ic]
    ds = s1 - s0
    # i is the searchsorted insertion point, so on 1 <= i <= K-1 the query lies in
    # (s0, s1] (left) or [s0, s1) (right) and ds > 0; the guard keeps the division clean
    # on the rows that are replaced below anyway.
    frac = np.divide(q - s0, ds, out=np.zeros(np.broadcast(q, ds).shape), where=ds > 0)
    out = t0 + frac * (t1 - t0)
    out = np.where(i <= 0, before, out)
    out = np.where(i >= K, after, out)
    return np.asarray(out, dtype=np.float64)


def project_onto_path(
    path: Any, xy: ArrayLike, *, max_jump: float | None = None, monotone: bool = True
) -> FloatArray:
    """Project recorded positions onto a closed path as unwrapped arc length (m).

    Each pose goes to the nearest point of the polyline among those within ``max_jump``
    metres of arc length (either way) from the previous pose's position, so a pose near a
    self-crossing stays on the branch the robot was on; the first pose takes the globally
    nearest point. Arc length is unwrapped across laps.

    Parameters
    ----------
    path : ClosedPath
        Needs ``vertices (M, 2)``, ``cumulative (M + 1,)`` and ``length``.
    xy : array_like, shape (K, 2)
        Recorded positions in metres, in time order.
    max_jump : float, optional
        Largest arc-length change between consecutive poses (default ``length / 4``).
    monotone : bool
        Replace small backward steps (noise) by the running maximum so the result is a
        valid :class:`Trajectory` ``s``.

    Returns
    -------
    ndarray, shape (K,)
        Unwrapped arc length in metres; the first value lies in ``[0, length)``.
    """
    P = np.asarray(xy, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 1:
        msg = f"poses must be an (K, 2) array of x, y in metres (got shape {P.shape})"
        raise InputError(msg)
    V = np.asarray(path.vertices, dtype=np.float64)
    cum = np.asarray(path.cumulative, dtype=np.float64)
    L = float(path.length)
    A = V
    B = np.roll(V, -1, axis=0)
    AB = B - A
    seg_len2 = np.einsum("ij,ij->i", AB, AB)
    jump = L / 4 if max_jump is None else float(max_jump)
    out = np.empty(P.shape[0])
    prev_w: float | None = None
    prev_u = 0.0
    for k in range(P.shape[0]):
        AP = P[k] - A
        dot = np.einsum("ij,ij->i", AP, AB)
        u = np.clip(
            np.divide(dot, seg_len2, out=np.zeros_like(seg_len2), where=seg_len2 > 0), 0.0, 1.0
        )
        foot = A + u[:, None] * AB
        d2 = np.sum((P[k] - foot) ** 2, axis=1)
        sw = np.mod(cum[:-1] + u * np.sqrt(seg_len2), L)
        if prev_w is None:
            j = int(np.argmin(d2))
            out[k] = sw[j]
            prev_w, prev_u = float(sw[j]), float(sw[j])
            continue
        delta = np.mod(sw - prev_w + L / 2, L) - L / 2
        ok = np.abs(delta) <= jump
        cand = np.where(ok, d2, np.inf) if np.any(ok) else d2
        j = int(np.argmin(cand))
        prev_u = prev_u + float(delta[j])
        prev_w = float(sw[j])
        out[k] = prev_u
    if monotone:
        out = np.maximum.accumulate(out)
    return out
