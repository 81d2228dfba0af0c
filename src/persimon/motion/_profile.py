"""Piecewise-constant speed profiles along a closed path."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import frozen
from persimon.errors import InputError

__all__ = ["SpeedProfile"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SpeedProfile:
    """A speed controller ``v(s)`` that is constant on each cell ``[b_i, b_{i+1})``.

    Parameters
    ----------
    breakpoints : array_like, shape (J + 1,)
        Strictly increasing arc lengths in metres, ``breakpoints[0] == 0`` and
        ``breakpoints[-1] == L`` (the path length).
    speed : array_like, shape (J,)
        Speed on each cell in m/s, all finite and > 0.

    Examples
    --------
    >>> p = SpeedProfile([0.0, 1.0, 3.0], [0.5, 2.0])
    >>> p.length, p.period            # 1/0.5 + 2/2 seconds
    (3.0, 3.0)
    >>> float(p.speed_at(2.5)), float(p.speed_at(3.5))   # s is taken modulo L
    (2.0, 0.5)
    """

    breakpoints: FloatArray
    speed: FloatArray

    def __post_init__(self) -> None:
        b = frozen(self.breakpoints)
        v = frozen(self.speed)
        if b.ndim != 1 or b.size < 2:
            msg = f"breakpoints must be a list of at least 2 arc lengths (got shape {b.shape})"
            raise InputError(msg)
        if v.shape != (b.size - 1,):
            msg = (
                f"speed must have one value per cell, {b.size - 1} for {b.size} breakpoints "
                f"(got {v.size})"
            )
            raise InputError(msg)
        if not np.all(np.isfinite(b)) or b[0] != 0.0 or np.any(np.diff(b) <= 0):
            msg = "breakpoints must start at 0 and increase strictly (got a list that does not)"
            raise InputError(msg)
        if not np.all(np.isfinite(v)) or np.any(v <= 0):
            bad = int(np.flatnonzero(~(np.isfinite(v) & (v > 0)))[0])
            msg = f"speed[{bad}] must be a finite speed > 0 m/s (got {v[bad]})"
            raise InputError(msg)
        object.__setattr__(self, "breakpoints", b)
        object.__setattr__(self, "speed", v)

    @classmethod
    def constant(cls, length: float, speed: float) -> SpeedProfile:
        """One cell covering the whole path at ``speed`` m/s."""
        return cls(np.array([0.0, float(length)]), np.array([float(speed)]))

    @property
    def length(self) -> float:
        """Path length ``L`` in metres."""
        return float(self.breakpoints[-1])

    @property
    def cell_lengths(self) -> FloatArray:
        """Length of each cell in metres, shape (J,)."""
        return np.diff(self.breakpoints)

    @property
    def slowness(self) -> FloatArray:
        """Inverse speed ``α_j = 1 / v_j`` in s/m, shape (J,)."""
        return 1.0 / self.speed

    @property
    def cell_times(self) -> FloatArray:
        """Time to traverse each cell in seconds, shape (J,)."""
        return self.cell_lengths / self.speed

    @property
    def period(self) -> float:
        """Lap time ``T = Σ_j |S_j| / v_j`` in seconds."""
        return float(np.sum(self.cell_times))

    def cell_index(self, s: ArrayLike) -> NDArray[np.intp]:
        """Index of the cell containing arc length ``s`` (taken modulo ``L``)."""
        sw = np.mod(np.asarray(s, dtype=np.float64), self.length)
        idx = np.searchsorted(self.breakpoints, sw, side="right") - 1
        return np.clip(idx, 0, self.speed.size - 1)

    def speed_at(self, s: ArrayLike) -> FloatArray:
        """Speed in m/s at arc length ``s`` (metres, any real; periodic)."""
        return self.speed[self.cell_index(s)]

    def time_to(self, s: ArrayLike) -> FloatArray:
        """Travel time in seconds from arc length 0 to unwrapped arc length ``s`` >= 0.

        Exact for the piecewise-constant profile: the cumulative time is piecewise linear
        in ``s`` with knots at the breakpoints, and adds one period per lap.
        """
        s = np.asarray(s, dtype=np.float64)
        laps = np.floor(s / self.length)
        sw = s - laps * self.length
        cum = np.concatenate(([0.0], np.cumsum(self.cell_times)))
        return laps * self.period + np.interp(sw, self.breakpoints, cum)

    def position_after(self, t: ArrayLike, start: float = 0.0) -> FloatArray:
        """Unwrapped arc length ``t`` seconds after leaving ``start`` (the inverse of time_to)."""
        t = np.asarray(t, dtype=np.float64) + float(self.time_to(start))
        laps = np.floor(t / self.period)
        tw = t - laps * self.period
        cum = np.concatenate(([0.0], np.cumsum(self.cell_times)))
        return laps * self.length + np.interp(tw, cum, self.breakpoints)

    def resampled(self, breakpoints: ArrayLike) -> SpeedProfile:
        """The same controller on refined breakpoints (each new cell inside one old cell)."""
        b = np.asarray(breakpoints, dtype=np.float64)
        mids = 0.5 * (b[:-1] + b[1:])
        return SpeedProfile(b, self.speed_at(mids))
