"""The field and the separations computed from recorded poses (monitor and replay).

Robots report pose samples ``(t, x, y)``; between samples the position is interpolated
linearly. The field is integrated on a fixed grid of step ``dt``: on each step a point is
covered by robot ``r`` iff the robot's interpolated position at the middle of the step lies in
its closed footprint disk, and ``Z ← max(0, Z + (p − Σ c_r) dt)`` is exact for that constant
rate (theory §7). A robot without samples around a time (not started, dead) covers nothing.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["FieldIntegrator", "Track"]

FloatArray = NDArray[np.float64]


@dataclass
class Track:
    """Pose samples of one robot, appended in time order (simulated s, metres).

    ``seg`` labels each sample with the incarnation of the agent that produced it: positions
    are never interpolated between two incarnations (a restarted agent starts elsewhere).
    """

    t: list[float] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    s: list[float] = field(default_factory=list)
    seg: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        if len(self.seg) != len(self.t):
            self.seg = [0] * len(self.t)

    def extend(self, t: Sequence[float], x: Sequence[float], y: Sequence[float],
               s: Sequence[float], seg: int = 0) -> None:
        """Append samples later than the last one (out-of-order or repeated ones are dropped)."""
        last = self.t[-1] if self.t else -math.inf
        for ti, xi, yi, si in zip(t, x, y, s, strict=True):
            if ti > last:
                self.t.append(ti)
                self.x.append(xi)
                self.y.append(yi)
                self.s.append(si)
                self.seg.append(seg)
                last = ti

    def positions(self, times: FloatArray, max_gap: float) -> FloatArray:
        """Interpolated ``(x, y)`` at ``times``, shape (K, 2); NaN where no sample pair within
        ``max_gap`` seconds brackets the time (robot absent)."""
        out = np.full((times.size, 2), np.nan)
        if len(self.t) < 2 or times.size == 0:
            return out
        lo = max(bisect.bisect_left(self.t, float(times[0])) - 1, 0)
        hi = min(bisect.bisect_right(self.t, float(times[-1])) + 1, len(self.t))
        t = np.asarray(self.t[lo:hi])
        if t.size < 2:
            return out
        x, y = np.asarray(self.x[lo:hi]), np.asarray(self.y[lo:hi])
        seg = np.asarray(self.seg[lo:hi])
        k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
        ok = ((times >= t[k]) & (times <= t[k + 1]) & (t[k + 1] - t[k] <= max_gap)
              & (seg[k] == seg[k + 1]))
        out[:, 0] = np.interp(times, t, x)
        out[:, 1] = np.interp(times, t, y)
        out[~ok] = np.nan
        return out


class FieldIntegrator:
    """Incremental fixed-step field from pose tracks, with pairwise minimum separations.

    Parameters
    ----------
    xy : array_like, shape (N, 2)
        Points (m).
    production : array_like, shape (N,)
        ``p(q)`` (field units / s).
    consumption : array_like, shape (R, N)
        ``c_r(q)`` (field units / s).
    radii : array_like, shape (R,)
        Footprint radii (m).
    dt : float
        Integration step (simulated s).
    max_gap : float
        Longest gap between two samples (s) across which a robot is interpolated.
    snapshot_times : array_like, optional
        Times (s) at which to keep the whole field: the field is kept at the first grid time
        at or after each (``snap_times`` has the grid times, ``snapshots`` the fields).

    Examples
    --------
    One point at the origin, production 1, a robot standing on it with consumption 3 for the
    first second, then gone: the field stays 0, then grows at 1 per second.

    >>> fi = FieldIntegrator([[0.0, 0.0]], [1.0], [[3.0]], [0.5], dt=0.1, max_gap=1.0)
    >>> tr = Track([0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    >>> fi.advance(2.0, [tr])
    >>> round(float(fi.Z[0]), 9)
    1.0
    """

    def __init__(self, xy: ArrayLike, production: ArrayLike, consumption: ArrayLike,
                 radii: ArrayLike, dt: float, max_gap: float,
                 snapshot_times: ArrayLike | None = None) -> None:
        self.xy = np.asarray(xy, dtype=np.float64)
        self.p = np.asarray(production, dtype=np.float64)
        self.c = np.asarray(consumption, dtype=np.float64)
        self.r2 = np.asarray(radii, dtype=np.float64) ** 2
        self.dt, self.max_gap = float(dt), float(max_gap)
        n = self.p.size
        self.Z = np.zeros(n)
        self.peak = np.zeros(n)
        self.t = 0.0
        self._k = 0
        self.times: list[float] = [0.0]
        self.max_field: list[float] = [0.0]
        R = self.c.shape[0]
        self.min_distance = np.full((R, R), np.inf)
        self.min_distance_time = np.full((R, R), np.nan)
        self._snap_due = [] if snapshot_times is None else sorted(
            float(x) for x in np.asarray(snapshot_times, dtype=np.float64))
        self.snap_times: list[float] = []
        self.snapshots: list[FloatArray] = []
        while self._snap_due and self._snap_due[0] <= 0.0:
            self._snap_due.pop(0)
            self.snap_times.append(0.0)
            self.snapshots.append(self.Z.copy())

    def advance(self, t_to: float, tracks: Sequence[Track], chunk: int = 256) -> None:
        """Integrate the field from the current time up to ``t_to`` (whole steps only)."""
        n_steps = math.floor((t_to - self.t) / self.dt + 1e-9)
        while n_steps > 0:
            k = min(n_steps, chunk)
            # Grid times are k·dt exactly (no accumulated rounding over long runs).
            ends: FloatArray = (self._k + 1 + np.arange(k, dtype=np.float64)) * self.dt
            mids: FloatArray = ends - 0.5 * self.dt
            pos = np.stack([tr.positions(mids, self.max_gap) for tr in tracks])  # (R, k, 2)
            d2 = ((pos[:, :, None, :] - self.xy[None, None, :, :]) ** 2).sum(axis=-1)
            covered = d2 <= self.r2[:, None, None]  # NaN positions compare False: absent
            rate = self.p[None, :] - np.einsum("rkn,rn->kn", covered, self.c)
            self._separations(pos, mids)
            for j in range(k):
                np.maximum(self.Z + rate[j] * self.dt, 0.0, out=self.Z)
                np.maximum(self.peak, self.Z, out=self.peak)
                self.times.append(float(ends[j]))
                self.max_field.append(float(self.Z.max()) if self.Z.size else 0.0)
                if self._snap_due and ends[j] >= self._snap_due[0] - 1e-9:
                    while self._snap_due and ends[j] >= self._snap_due[0] - 1e-9:
                        self._snap_due.pop(0)
                    self.snap_times.append(float(ends[j]))
                    self.snapshots.append(self.Z.copy())
            self._k += k
            self.t = float(ends[-1])
            n_steps -= k

    def _separations(self, pos: FloatArray, times: FloatArray) -> None:
        R = pos.shape[0]
        for a in range(R):
            for b in range(a + 1, R):
                d = np.hypot(*(pos[a] - pos[b]).T)
                if np.all(np.isnan(d)):
                    continue
                j = int(np.nanargmin(d))
                if d[j] < self.min_distance[a, b]:
                    self.min_distance[a, b] = self.min_distance[b, a] = d[j]
                    self.min_distance_time[a, b] = self.min_distance_time[b, a] = times[j]

    @property
    def peak_field(self) -> float:
        """Largest field value so far over all points."""
        return float(self.peak.max()) if self.peak.size else 0.0
