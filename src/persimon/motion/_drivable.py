"""Drivable speed profiles: the cell speeds with constant-acceleration ramps between them."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import frozen
from persimon.errors import InputError
from persimon.motion._profile import SpeedProfile

__all__ = ["DrivableProfile", "per_cell"]

FloatArray = NDArray[np.float64]


def per_cell(value: float | ArrayLike | None, cells: int, name: str) -> FloatArray:
    """An acceleration limit as one value per cell (m/s², ``inf`` = unlimited).

    ``None`` means unlimited; a scalar applies to every cell; an array must have one value
    per cell. Every value must be > 0 (``inf`` allowed).
    """
    if value is None:
        return np.full(cells, np.inf)
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(cells, float(a))
    if a.shape != (cells,):
        msg = f"{name} must be a scalar or one value per cell ({cells}) (got shape {a.shape})"
        raise InputError(msg)
    if np.any(np.isnan(a)) or np.any(a <= 0):
        bad = int(np.flatnonzero(np.isnan(a) | (a <= 0))[0])
        msg = f"{name}[{bad}] must be an acceleration > 0 m/s^2 (got {a[bad]})"
        raise InputError(msg)
    return a


@dataclass(frozen=True, eq=False, init=False)
class DrivableProfile:
    """The fastest motion below a cell profile that respects acceleration limits.

    The speed envelope ``v_d(s) <= v(s)`` is the largest function below the cell speeds
    ``v_j`` whose square changes no faster than ``2 a_max`` forward and ``2 d_max`` backward
    along ``s`` (periodic around the loop). ``v_d(s)^2`` is then piecewise linear in ``s``,
    so on each piece the robot moves with a constant acceleration in time: it brakes
    *before* a slower cell (the ramp lies in the faster cell and ends at the boundary) and
    accelerates *after* it. Cells too short for a full ramp never reach their own speed.

    The limit that applies at ``s`` is that of the cell containing ``s``; ``inf`` means no
    limit (the speed may jump at a boundary, as in :class:`SpeedProfile`).

    Parameters
    ----------
    profile : SpeedProfile
        Cell speeds ``v_j`` (the upper bound).
    max_accel, max_decel : float or array_like, shape (J,), optional
        Largest acceleration and braking deceleration in m/s² (> 0; ``None``/``inf``:
        unlimited), per cell or for all.

    Attributes
    ----------
    knots : ndarray, shape (N + 1,)
        Arc lengths of the constant-acceleration pieces, from 0 to ``L``.
    e0, e1 : ndarray, shape (N,)
        ``v_d^2`` at the start and end of each piece (m²/s²); equal across a knot where
        acceleration is limited on both sides.
    accel : ndarray, shape (N,)
        Constant acceleration on each piece in m/s² (``(e1 - e0) / (2 Δs)``).
    cell : ndarray of int, shape (N,)
        The cell each piece lies in.
    piece_times : ndarray, shape (N,)
        Time on each piece, ``2 Δs / (v0 + v1)`` (exact for constant acceleration).

    Examples
    --------
    >>> p = SpeedProfile([0.0, 4.0, 8.0], [1.0, 2.0])
    >>> d = DrivableProfile(p, max_accel=1.0, max_decel=1.0)
    >>> d.knots.tolist()            # v² ramps 1 -> 4 over 1.5 m at 1 m/s² each way
    [0.0, 4.0, 5.5, 6.5, 8.0]
    >>> round(d.period, 12)         # 4 + 1 + 0.5 + 1 s
    6.5
    """

    profile: SpeedProfile
    max_accel: FloatArray
    max_decel: FloatArray
    knots: FloatArray = field(repr=False)
    e0: FloatArray = field(repr=False)
    e1: FloatArray = field(repr=False)
    accel: FloatArray = field(repr=False)
    cell: NDArray[np.intp] = field(repr=False)
    piece_times: FloatArray = field(repr=False)

    def __init__(
        self,
        profile: SpeedProfile,
        max_accel: float | ArrayLike | None = None,
        max_decel: float | ArrayLike | None = None,
    ) -> None:
        J = profile.speed.size
        aa = per_cell(max_accel, J, "max_accel")
        ad = per_cell(max_decel, J, "max_decel")
        object.__setattr__(self, "profile", profile)
        object.__setattr__(self, "max_accel", frozen(aa))
        object.__setattr__(self, "max_decel", frozen(ad))
        knots, e0, e1, cell = _envelope(profile, aa, ad)
        ds = np.diff(knots)
        # A ramp's slope is its cell's limit by construction; (e1 - e0) / 2 ds only recovers it
        # to the rounding of e over ds, which on pieces of 1e-7 m (B-spline renderings) is
        # 1e-9 relative: the slope is clipped to the limits, so |a| never exceeds them (the
        # speed at the piece's end moves by the same rounding, ~1e-15 m/s).
        with np.errstate(invalid="ignore"):
            accel = np.clip((e1 - e0) / (2.0 * ds), -ad[cell], aa[cell])
        v0, v1 = np.sqrt(e0), np.sqrt(e1)
        for name, val in (
            ("knots", knots),
            ("e0", e0),
            ("e1", e1),
            ("accel", accel),
            ("piece_times", 2.0 * ds / (v0 + v1)),
        ):
            object.__setattr__(self, name, frozen(val))
        object.__setattr__(self, "cell", frozen(cell, np.intp))

    # ------------------------------------------------------------------ properties
    @property
    def length(self) -> float:
        """Path length ``L`` in metres."""
        return self.profile.length

    @property
    def limited(self) -> bool:
        """Whether any acceleration or braking limit is finite."""
        return bool(np.any(np.isfinite(self.max_accel)) or np.any(np.isfinite(self.max_decel)))

    @property
    def period(self) -> float:
        """Lap time in seconds, exact: ``Σ 2 Δs / (v0 + v1)`` over the pieces."""
        return float(np.sum(self.piece_times))

    @property
    def cumulative_times(self) -> FloatArray:
        """Time from arc length 0 to each knot in seconds, shape (N + 1,)."""
        return np.concatenate(([0.0], np.cumsum(self.piece_times)))

    @property
    def cell_times(self) -> FloatArray:
        """Time spent in each cell in seconds, shape (J,)."""
        out = np.bincount(self.cell, self.piece_times, minlength=self.profile.speed.size)
        return np.asarray(out, dtype=np.float64)

    @property
    def peak_accel(self) -> float:
        """Largest acceleration used in m/s² (0 if the speed never rises)."""
        return float(max(0.0, np.max(self.accel)))

    @property
    def peak_decel(self) -> float:
        """Largest braking deceleration used in m/s² (0 if the speed never falls)."""
        return float(max(0.0, -np.min(self.accel)))

    # ------------------------------------------------------------------ queries
    def reduce(self, s: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(laps, rest)`` with ``s = laps L + rest`` and ``0 <= rest < L`` for every ``s``.

        The one reduction every lookup uses: ``s / L`` can round up to an integer for ``s``
        just below ``k L``, which would give ``rest < 0``; such values move to the lap below,
        and a ``rest`` that rounds to ``L`` starts the next lap.
        """
        L = self.length
        sa = np.asarray(s, dtype=np.float64)
        laps = np.floor(sa / L)
        rest = sa - laps * L
        low = rest < 0.0
        laps = np.where(low, laps - 1.0, laps)
        rest = np.where(low, rest + L, rest)
        high = rest >= L
        laps = np.where(high, laps + 1.0, laps)
        rest = np.where(high, 0.0, rest)
        return np.asarray(laps), np.asarray(rest)

    def piece_index(self, s: ArrayLike) -> NDArray[np.intp]:
        """Index of the piece containing arc length ``s`` (taken modulo ``L``)."""
        _, sw = self.reduce(s)
        idx = np.searchsorted(self.knots, sw, side="right") - 1
        return np.asarray(np.clip(idx, 0, self.e0.size - 1), dtype=np.intp)

    def speed_at(self, s: ArrayLike) -> FloatArray:
        """``v_d(s)`` in m/s (right limit at a knot); periodic in ``s``."""
        _, sw = self.reduce(s)
        i = self.piece_index(sw)
        x = np.maximum(sw - self.knots[i], 0.0)
        return np.asarray(np.sqrt(np.maximum(self.e0[i] + 2.0 * self.accel[i] * x, 0.0)))

    def time_to(self, s: ArrayLike) -> FloatArray:
        """Travel time in seconds from arc length 0 to unwrapped arc length ``s`` >= 0.

        Exact: on a piece, ``t = 2 x / (v0 + v(x))`` with ``v(x) = sqrt(v0² + 2 a x)``.
        """
        laps, sw = self.reduce(s)
        i = self.piece_index(sw)
        x = np.maximum(sw - self.knots[i], 0.0)
        v0 = np.sqrt(self.e0[i])
        vx = np.sqrt(np.maximum(self.e0[i] + 2.0 * self.accel[i] * x, 0.0))
        return np.asarray(laps * self.period + self.cumulative_times[i] + 2.0 * x / (v0 + vx))

    def position_after(self, t: ArrayLike, start: float = 0.0) -> FloatArray:
        """Unwrapped arc length ``t`` seconds after leaving ``start`` (inverse of time_to)."""
        T = self.period
        tt = np.asarray(t, dtype=np.float64) + float(self.time_to(start))
        laps = np.floor(tt / T)
        tw = tt - laps * T
        cum = self.cumulative_times
        i = np.clip(np.searchsorted(cum, tw, side="right") - 1, 0, self.e0.size - 1)
        tau = np.minimum(tw - cum[i], self.piece_times[i])
        x = np.sqrt(self.e0[i]) * tau + 0.5 * self.accel[i] * tau * tau
        x = np.clip(x, 0.0, np.diff(self.knots)[i])
        return np.asarray(laps * self.length + self.knots[i] + x)


def _push(cap: FloatArray, gain: FloatArray) -> FloatArray:
    """``f_j = min(cap_{j-1}, f_{j-1} + gain_{j-1})`` around the loop, for every ``j``.

    Each step is the min-plus affine map ``x -> min(A, x + B)``; such maps compose as
    ``(A2, B2) ∘ (A1, B1) = (min(A2, A1 + B2), B1 + B2)``, so a doubling (Hillis–Steele)
    prefix scan over two laps gives every ``f`` in ``log2(2J)`` vector steps with only
    additions of non-negative numbers and minima (no cancellation; ``inf`` gains stay ``inf``).
    Two laps suffice: a constraint from more than a lap upstream is dominated by the same cell
    one lap later.
    """
    J = cap.size
    A = np.tile(cap, 2)
    B = np.tile(gain, 2)
    d = 1
    while d < 2 * J:
        A_new = A.copy()
        A_new[d:] = np.minimum(A[d:], A[:-d] + B[d:])
        B_new = B.copy()
        B_new[d:] = B[:-d] + B[d:]
        A, B = A_new, B_new
        d *= 2
    # A[i] is f at boundary (i + 1) mod J; take the second lap, i = J - 1 .. 2J - 2.
    return np.asarray(A[J - 1 : 2 * J - 1], dtype=np.float64)


def _envelope(
    profile: SpeedProfile, aa: FloatArray, ad: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.intp]]:
    """Pieces of ``v_d(s)^2``: the lower envelope of caps and forward/backward ramps.

    With ``E = v²``: ``E <= v_j²`` on cell ``j``, ``E' <= 2 a_max``, ``-E' <= 2 d_max``.
    The largest such ``E`` is ``min`` over cells of the cap pushed along by the limits; in
    cell ``j`` that is ``min(c_j, f_j + 2 a_j x, g_j + 2 d_j (ℓ_j - x))`` where ``f_j``
    (``g_j``) is the best value entering (leaving) the cell from upstream (downstream).
    The three lines give at most three pieces per cell: the acceleration ramp up to
    ``x_1``, the cruise, the braking ramp from ``x_2``; or, when the cell is too short for
    both ramps to reach ``c_j``, the two ramps meeting at ``x_c``.
    """
    b = profile.breakpoints
    c = profile.speed**2
    ell = np.diff(b)
    J = c.size
    with np.errstate(invalid="ignore", over="ignore"):
        up = 2.0 * aa * ell
        down = 2.0 * ad * ell
    f = _push(c, up)
    g = _push(c[::-1], down[::-1])[::-1]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        inc = np.isfinite(aa) & (f < c)
        dec = np.isfinite(ad) & (g < c)
        x1 = np.where(inc, np.clip((c - f) / (2.0 * aa), 0.0, ell), 0.0)
        x2 = np.where(dec, np.clip(ell - (c - g) / (2.0 * ad), 0.0, ell), ell)
        meet = x1 > x2  # both finite here: inc and dec
        xc = np.where(meet, np.clip((g + down - f) / (2.0 * (aa + ad)), 0.0, ell), 0.0)
        x1 = np.where(meet, xc, x1)
        x2 = np.where(meet, xc, x2)

        def value(x: FloatArray) -> FloatArray:
            # The envelope at x: the lowest of the cap and the two ramp lines.
            ramp_up = np.where(inc, f + 2.0 * aa * x, np.inf)
            ramp_down = np.where(dec, g + 2.0 * ad * (ell - x), np.inf)
            return np.asarray(np.minimum(c, np.minimum(ramp_up, ramp_down)))

        ea, eb, ec, ed = value(np.zeros(J)), value(x1), value(x2), value(ell)
    # Three candidate pieces per cell, in order: [0, x1], [x1, x2], [x2, ell].
    starts = np.column_stack((b[:-1], b[:-1] + x1, b[:-1] + x2)).ravel()
    ends = np.column_stack((b[:-1] + x1, b[:-1] + x2, b[1:])).ravel()
    e0 = np.column_stack((ea, eb, ec)).ravel()
    e1 = np.column_stack((eb, ec, ed)).ravel()
    cells = np.repeat(np.arange(J), 3)
    # Keep pieces longer than rounding at the scale of the path (shorter ones are absorbed by
    # the next piece, which then starts where the dropped one did).
    keep = (ends - starts) > 1e-12 * max(float(b[-1]), 1.0)
    # A cell keeps at least its longest piece.
    none = ~keep.reshape(J, 3).any(axis=1)
    longest = np.argmax((ends - starts).reshape(J, 3), axis=1)
    keep[(np.arange(J) * 3 + longest)[none]] = True
    kn = np.append(starts[keep], b[-1])
    kn[0] = 0.0
    E0 = np.maximum(e0[keep], 0.0)
    E1 = np.maximum(e1[keep], 0.0)
    # Where the limits make v_d continuous, the two sides of a knot are the same min of the
    # same numbers (see the recursion), equal up to the rounding of the line evaluations;
    # make them equal so continuity holds exactly (periodically across s = 0 too).
    # Without any limit on either side the speed may jump: those knots are left alone.
    cell_k = cells[keep]
    lim = np.isfinite(aa[cell_k]) | np.isfinite(ad[cell_k])
    nxt = np.roll(E0, -1)
    join = (np.abs(E1 - nxt) <= 1e-12 * np.maximum(E1, nxt)) & (lim | np.roll(lim, -1))
    E0 = np.where(np.roll(join, 1), np.roll(E1, 1), E0)
    return kn, E0, E1, cell_k
