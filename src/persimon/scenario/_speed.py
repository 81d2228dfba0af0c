"""Position-dependent speed limits: piecewise-constant ``v_min(s)``, ``v_max(s)`` and the
acceleration and braking limits ``a_max(s)``, ``d_max(s)``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import frozen, unique
from persimon.errors import ScenarioError

__all__ = ["SpeedLimits"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SpeedLimits:
    """Speed limits ``v_min <= v(s) <= v_max`` constant on pieces ``[B_k, B_{k+1})``.

    Parameters
    ----------
    breakpoints : array_like, shape (K + 1,)
        Strictly increasing arc lengths in metres from 0 to the path length ``L``.
    v_min, v_max : array_like, shape (K,)
        Minimum and maximum speed on each piece, m/s, with ``0 <= v_min <= v_max``, ``v_max > 0``
        (``v_max`` may be ``inf`` only where no limit applies; scenario files always give one).
    max_accel, max_decel : array_like, shape (K,), optional
        Largest acceleration and braking deceleration on each piece, m/s², ``> 0``; ``inf``
        (the default) where there is no limit.

    Adjacent pieces with equal limits are merged, so two descriptions of the same limits give
    the same breakpoints.

    Examples
    --------
    >>> lim = SpeedLimits([0.0, 2.0, 5.0, 10.0], [0.1, 0.1, 0.2], [1.0, 0.5, 0.5])
    >>> vmin, vmax = lim.cell_bounds([0.0, 4.0, 10.0])
    >>> vmin.tolist(), vmax.tolist()   # cell [0, 4) sees both the 1.0 and the 0.5 maximum
    ([0.1, 0.2], [0.5, 0.5])
    """

    breakpoints: FloatArray
    v_min: FloatArray
    v_max: FloatArray
    max_accel: FloatArray = field(default_factory=lambda: np.empty(0))
    max_decel: FloatArray = field(default_factory=lambda: np.empty(0))

    def __post_init__(self) -> None:
        b = np.asarray(self.breakpoints, dtype=np.float64)
        lo = np.asarray(self.v_min, dtype=np.float64)
        hi = np.asarray(self.v_max, dtype=np.float64)
        acc = _accel_array(self.max_accel, lo.size, "max_accel")
        dec = _accel_array(self.max_decel, lo.size, "max_decel")
        if b.ndim != 1 or b.size < 2 or b[0] != 0.0 or np.any(np.diff(b) <= 0):
            msg = (
                f"speed limit breakpoints must start at 0 and increase strictly (got {b.tolist()})"
            )
            raise ScenarioError(msg)
        if lo.shape != (b.size - 1,) or hi.shape != (b.size - 1,):
            msg = (
                f"speed limits need one v_min and one v_max per piece, {b.size - 1} "
                f"(got {lo.size} and {hi.size})"
            )
            raise ScenarioError(msg)
        bad = ~(np.isfinite(lo) & (lo >= 0) & (hi >= lo) & (hi > 0) & ~np.isnan(hi))
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            msg = (
                f"speed limits on [{b[k]:g}, {b[k + 1]:g}) m must satisfy "
                f"0 <= v_min <= v_max, v_max > 0 (got v_min {lo[k]:g}, v_max {hi[k]:g} m/s)"
            )
            raise ScenarioError(msg)
        # Merge equal neighbours so the representation is canonical.
        keep = np.ones(lo.size, dtype=bool)
        keep[1:] = (
            (lo[1:] != lo[:-1])
            | (hi[1:] != hi[:-1])
            | (acc[1:] != acc[:-1])
            | (dec[1:] != dec[:-1])
        )
        starts = np.flatnonzero(keep)
        object.__setattr__(self, "breakpoints", frozen(np.append(b[starts], b[-1])))
        object.__setattr__(self, "v_min", frozen(lo[starts]))
        object.__setattr__(self, "v_max", frozen(hi[starts]))
        object.__setattr__(self, "max_accel", frozen(acc[starts]))
        object.__setattr__(self, "max_decel", frozen(dec[starts]))

    @classmethod
    def constant(cls, length: float, v_min: float, v_max: float) -> SpeedLimits:
        """The same limits on the whole path of ``length`` metres."""
        return cls(np.array([0.0, float(length)]), np.array([v_min]), np.array([v_max]))

    @property
    def length(self) -> float:
        """Path length ``L`` in metres."""
        return float(self.breakpoints[-1])

    @property
    def is_constant(self) -> bool:
        """True if the limits are the same along the whole path."""
        return self.v_min.size == 1

    @property
    def accel_limited(self) -> bool:
        """True if an acceleration or braking limit applies somewhere."""
        return bool(np.any(np.isfinite(self.max_accel)) or np.any(np.isfinite(self.max_decel)))

    def cell_accel_bounds(
        self, breakpoints: ArrayLike, *, atol: float = 1e-9
    ) -> tuple[FloatArray, FloatArray]:
        """Per cell: the smallest ``max_accel`` and ``max_decel`` of the pieces it meets (m/s²).

        A cell that straddles two stretches takes the stricter limit, so a motion within
        the cell limits respects the limits of every stretch. ``atol`` as in
        :meth:`cell_bounds`.
        """
        b = np.asarray(breakpoints, dtype=np.float64)
        fine = np.union1d(np.clip(b, 0.0, self.length), self.breakpoints)
        fine = fine[(fine >= b[0]) & (fine <= b[-1])]
        lo, hi = fine[:-1], fine[1:]
        mid = 0.5 * (lo + hi)
        piece = np.clip(
            np.searchsorted(self.breakpoints, mid, side="right") - 1, 0, self.v_min.size - 1
        )
        cell = np.clip(np.searchsorted(b, mid, side="right") - 1, 0, b.size - 2)
        ok = (hi - lo) >= atol
        J = b.size - 1
        acc = np.full(J, np.inf)
        dec = np.full(J, np.inf)
        np.minimum.at(acc, cell[ok], self.max_accel[piece[ok]])
        np.minimum.at(dec, cell[ok], self.max_decel[piece[ok]])
        return acc, dec

    def at(self, s: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Limits ``(v_min(s), v_max(s))`` at arc lengths ``s`` (taken modulo ``L``), m/s."""
        q = np.mod(np.asarray(s, dtype=np.float64), self.length)
        k = np.clip(np.searchsorted(self.breakpoints, q, side="right") - 1, 0, self.v_min.size - 1)
        return self.v_min[k], self.v_max[k]

    def cell_bounds(
        self, breakpoints: ArrayLike, *, atol: float = 1e-9
    ) -> tuple[FloatArray, FloatArray]:
        """Per cell ``[b_j, b_{j+1})``: the largest ``v_min`` and smallest ``v_max`` in it.

        These are the box bounds of theory §3: a slowness ``α_j`` on cell ``j`` is allowed iff
        ``1 / vmax_cell[j] <= α_j <= 1 / vmin_cell[j]``.

        Parameters
        ----------
        breakpoints : array_like, shape (J + 1,)
            Strictly increasing cell boundaries within ``[0, L]`` (metres).
        atol : float
            Overlaps between a cell and a limit piece shorter than this (metres) are ignored,
            so that a cell boundary a rounding error away from a limit breakpoint does not
            pick up the neighbouring limits. A cell shorter than ``atol`` takes the limits
            at its midpoint.

        Returns
        -------
        vmin_cell, vmax_cell : ndarray, shape (J,)
            m/s.
        """
        b = np.asarray(breakpoints, dtype=np.float64)
        L = self.length
        if b.ndim != 1 or b.size < 2 or np.any(np.diff(b) <= 0) or b[0] < -atol or b[-1] > L + atol:
            msg = (
                f"cell breakpoints must increase strictly within [0, {L:g}] m "
                f"(got {b.size} values from {b.min() if b.size else 'none'})"
            )
            raise ScenarioError(msg)
        # Refine: every elementary interval of the union of both breakpoint sets lies in one
        # limit piece and one cell, so max/min over the elementary intervals of a cell is
        # exactly max/min over the pieces it meets.
        fine = np.union1d(np.clip(b, 0.0, L), self.breakpoints)
        fine = fine[(fine >= b[0]) & (fine <= b[-1])]
        lo, hi = fine[:-1], fine[1:]
        mid = 0.5 * (lo + hi)
        piece = np.clip(
            np.searchsorted(self.breakpoints, mid, side="right") - 1, 0, self.v_min.size - 1
        )
        cell = np.clip(np.searchsorted(b, mid, side="right") - 1, 0, b.size - 2)
        long_enough = (hi - lo) >= atol
        J = b.size - 1
        vmin_cell = np.full(J, -np.inf)
        vmax_cell = np.full(J, np.inf)
        np.maximum.at(vmin_cell, cell[long_enough], self.v_min[piece[long_enough]])
        np.minimum.at(vmax_cell, cell[long_enough], self.v_max[piece[long_enough]])
        short = np.isneginf(vmin_cell)
        if np.any(short):
            at_lo, at_hi = self.at(0.5 * (b[:-1][short] + b[1:][short]))
            vmin_cell[short] = at_lo
            vmax_cell[short] = at_hi
        return vmin_cell, vmax_cell


def _accel_array(value: ArrayLike, pieces: int, name: str) -> FloatArray:
    a = np.asarray(value, dtype=np.float64)
    if a.size == 0:
        return np.full(pieces, np.inf)
    if a.shape != (pieces,) or np.any(np.isnan(a)) or np.any(a <= 0):
        msg = (
            f"speed limit {name} needs one value > 0 m/s^2 (or inf) per piece, {pieces} "
            f"(got {a.tolist()})"
        )
        raise ScenarioError(msg)
    return a


Override = tuple[float, float, float | None, float | None, float | None, float | None]


def _override(o: Sequence[float | None]) -> Override:
    """``(from, to, min, max[, max_accel, max_decel])`` padded with ``None`` to six fields."""
    rest = [*o[2:], None, None, None, None][:4]
    return (float(o[0] or 0.0), float(o[1] or 0.0), rest[0], rest[1], rest[2], rest[3])


def _stretch_mask(lo: FloatArray, hi: FloatArray, start: float, stop: float) -> NDArray[np.bool_]:
    """Cells ``[lo, hi)`` lying in ``[start, stop)``, wrapping across 0 when start > stop."""
    mid = 0.5 * (lo + hi)
    if start < stop:
        return (mid >= start) & (mid < stop)
    return (mid >= start) | (mid < stop)


def build_speed_limits(
    *,
    where: str,
    length: float,
    v_min: float,
    v_max: float,
    overrides: Sequence[Sequence[float | None]],
    lateral_acceleration: float | None,
    vertex_s: FloatArray | None,
    vertex_curvature: FloatArray | None,
    max_accel: float | None = None,
    max_decel: float | None = None,
) -> SpeedLimits:
    """Assemble the limits of one robot and check ``v_min <= v_max`` everywhere.

    ``where`` is the field path of the robot's ``speed`` (``robots[1].speed``). Overrides
    apply in order; a later one replaces earlier values on its stretch. The lateral limit
    caps ``v_max`` on each polyline segment at ``sqrt(a_max / κ)`` with ``κ`` the larger
    curvature of the segment's two vertices (``vertex_s`` has the ``M + 1`` cumulative arc
    lengths, ``vertex_curvature`` the ``M`` vertex curvatures). Each override is
    ``(from, to, min, max)`` or ``(from, to, min, max, max_accel, max_decel)`` (``None``:
    keep); ``max_accel``/``max_decel`` are the base acceleration limits (``None``: none).
    """
    if v_min > v_max:
        msg = f"{where}.min: must be <= {where}.max = {v_max:g} m/s (got {v_min:g})"
        raise ScenarioError(msg)
    # "from"/"to" are always given (the schema requires them); min/max/accel may be None.
    ov = [_override(o) for o in overrides]
    cuts = [0.0, length]
    for k, (start, stop, *_) in enumerate(ov):
        for key, value in (("from", start), ("to", stop)):
            if value > length:
                msg = (
                    f"{where}.overrides[{k}].{key}: must be within the path length "
                    f"[0, {length:g}] m (got {value:g})"
                )
                raise ScenarioError(msg)
        cuts += [start, stop]
    b = unique(np.clip(np.array(cuts), 0.0, length))
    lo_s, hi_s = b[:-1], b[1:]
    vmin = np.full(lo_s.size, v_min)
    vmax = np.full(lo_s.size, v_max)
    acc = np.full(lo_s.size, np.inf if max_accel is None else float(max_accel))
    dec = np.full(lo_s.size, np.inf if max_decel is None else float(max_decel))
    for k, (start, stop, omin, omax, oacc, odec) in enumerate(ov):
        mask = _stretch_mask(lo_s, hi_s, start, stop)
        if omin is not None:
            vmin[mask] = omin
        if omax is not None:
            vmax[mask] = omax
        if oacc is not None:
            acc[mask] = oacc
        if odec is not None:
            dec[mask] = odec
        bad = mask & (vmin > vmax)
        if np.any(bad):
            j = int(np.flatnonzero(bad)[0])
            msg = (
                f"{where}.overrides[{k}]: the minimum speed {vmin[j]:g} m/s exceeds the maximum "
                f"{vmax[j]:g} m/s on [{lo_s[j]:g}, {hi_s[j]:g}) m; give min <= max there"
            )
            raise ScenarioError(msg)
    if lateral_acceleration is not None:
        if vertex_s is None or vertex_curvature is None:
            msg = (
                f"{where}.lateral_acceleration: needs a smooth path (circle, ellipse, "
                "rounded_rectangle or spline) with a known curvature; a polyline's corners "
                "have unbounded curvature (got a polyline path)"
            )
            raise ScenarioError(msg)
        kappa = np.abs(np.asarray(vertex_curvature, dtype=np.float64))
        seg_kappa = np.maximum(kappa, np.roll(kappa, -1))
        with np.errstate(divide="ignore"):
            seg_vmax = np.where(seg_kappa > 0, np.sqrt(lateral_acceleration / seg_kappa), np.inf)
        seg_s = np.asarray(vertex_s, dtype=np.float64)
        fine = np.union1d(b, seg_s)
        lo_f, hi_f = fine[:-1], fine[1:]
        mid = 0.5 * (lo_f + hi_f)
        piece = np.clip(np.searchsorted(b, mid, side="right") - 1, 0, vmin.size - 1)
        seg = np.clip(np.searchsorted(seg_s, mid, side="right") - 1, 0, seg_vmax.size - 1)
        vmin = vmin[piece]
        acc, dec = acc[piece], dec[piece]
        vmax = np.minimum(vmax[piece], seg_vmax[seg])
        b = fine
        bad = vmin > vmax
        if np.any(bad):
            j = int(np.flatnonzero(bad)[0])
            msg = (
                f"{where}.lateral_acceleration: the limit sqrt(a_max / curvature) = "
                f"{vmax[j]:.4g} m/s on [{fine[j]:.4g}, {fine[j + 1]:.4g}) m of arc length is "
                f"below the minimum speed {vmin[j]:g} m/s (got lateral_acceleration "
                f"{lateral_acceleration:g} m/s²); raise it, lower the minimum speed there, or "
                "use a gentler path"
            )
            raise ScenarioError(msg)
    return SpeedLimits(b, vmin, vmax, acc, dec)
