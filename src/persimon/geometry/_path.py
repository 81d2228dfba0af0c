"""The frozen closed path a robot travels, parametrised by arc length."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import frozen
from persimon.errors import ScenarioError
from persimon.geometry import _polyline as pl
from persimon.geometry._smooth import MAX_VERTICES, sample_curve

__all__ = ["MAX_COORDINATE", "MAX_VERTICES", "MIN_SIZE", "ClosedPath"]

FloatArray = NDArray[np.float64]

#: Largest coordinate or length accepted, metres: far beyond any field, and small enough
#: that squares and sums of coordinates never overflow.
MAX_COORDINATE = 1e9
#: Smallest size (radius, semi-axis, side, spline extent) of a smooth path, metres: below it
#: curvatures overflow, and no robot drives such a path.
MIN_SIZE = 1e-6


def _xy(value: ArrayLike, what: str) -> FloatArray:
    """A finite (2,) point within the coordinate limit."""
    p = np.asarray(value, dtype=np.float64)
    if p.shape != (2,) or not np.all(np.abs(p) <= MAX_COORDINATE):
        msg = (
            f"{what} must be a point [x, y] with finite coordinates within ±{MAX_COORDINATE:g} m "
            f"(got {np.asarray(value).tolist()})"
        )
        raise ScenarioError(msg)
    return p


def _positive(value: float, what: str, minimum: float = 0.0) -> float:
    v = float(value)
    if not (minimum < v <= MAX_COORDINATE) or v == 0.0:
        low = f"at least {minimum:g} m" if minimum > 0 else "> 0 m"
        msg = f"{what} must be a length {low} and at most {MAX_COORDINATE:g} m (got {value})"
        raise ScenarioError(msg)
    return v


def _distinct_loop(points: ArrayLike, what: str) -> FloatArray:
    """Points as an (M, 2) array without consecutive duplicates or a repeated closing point."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        msg = f"{what} must be a list of [x, y] pairs (got an array of shape {p.shape})"
        raise ScenarioError(msg)
    if not np.all(np.abs(p) <= MAX_COORDINATE):
        bad = int(np.flatnonzero(~np.all(np.abs(p) <= MAX_COORDINATE, axis=1))[0])
        msg = (
            f"{what}[{bad}] must be finite coordinates within ±{MAX_COORDINATE:g} m "
            f"(got {p[bad].tolist()})"
        )
        raise ScenarioError(msg)
    if p.shape[0] > 0:
        keep = np.ones(p.shape[0], dtype=bool)
        keep[1:] = np.any(p[1:] != p[:-1], axis=1)
        p = p[keep]
        # Users often close the loop explicitly by repeating the first point.
        while p.shape[0] > 1 and np.all(p[-1] == p[0]):
            p = p[:-1]
    if p.shape[0] < 3:
        msg = (
            f"path needs at least 3 distinct {what} (got {p.shape[0]}); give the corners of "
            "a closed loop (the last one joins the first)"
        )
        raise ScenarioError(msg)
    return p


def _angle(value: float, what: str) -> float:
    v = float(value)
    if not math.isfinite(v):
        msg = f"{what} must be a finite angle in radians (got {value})"
        raise ScenarioError(msg)
    return v


def _rotation(angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _circle_count(
    radius: float, tolerance: float, turn: float, what: str, limit: int = MAX_VERTICES
) -> int:
    """Fewest equal chords over an arc of ``turn`` radians with sagitta ≤ tolerance."""
    # Sagitta of a chord spanning angle φ: R (1 - cos(φ / 2)).
    if tolerance >= radius:
        return 1
    half = math.acos(1.0 - tolerance / radius)
    if half == 0.0 or turn / (2.0 * half) > limit:
        msg = (
            f"{what} needs more than {limit} vertices to stay within the tolerance "
            f"{tolerance} m of a {radius} m radius; use a larger tolerance"
        )
        raise ScenarioError(msg)
    return max(1, math.ceil(turn / (2.0 * half) - 1e-12))


@dataclass(frozen=True, eq=False)
class ClosedPath:
    """A closed polyline travelled in vertex order, parametrised by arc length.

    Build one with the constructors (:meth:`polyline`, :meth:`circle`, :meth:`ellipse`,
    :meth:`rounded_rectangle`, :meth:`spline`) rather than directly. A smooth source is
    sampled into a polyline whose distance to the curve is at most ``source_error``
    (``≤ tolerance``); every geometric query (coverage, zones, tracking) then runs on that
    polyline exactly.

    Parameters
    ----------
    vertices : array_like, shape (M, 2)
        Vertices in metres; segment ``k`` joins vertex ``k`` to vertex ``(k + 1) % M``.
    cumulative : array_like, shape (M + 1,)
        Arc length at each vertex, ``cumulative[0] == 0``, ``cumulative[-1] == length``.
    length : float
        Total length ``L`` in metres.
    source_error : float
        Bound on the distance between this polyline and the smooth curve it samples, metres
        (0 for a user polyline).
    curvature : array_like, shape (M,), optional
        Signed curvature of the smooth source at each vertex, 1/m (positive turning left);
        ``None`` for a user polyline.

    Examples
    --------
    >>> p = ClosedPath.polyline([[0, 0], [4, 0], [4, 3], [0, 3], [0, 0]])
    >>> p.length, p.vertices.shape
    (14.0, (4, 2))
    >>> p.point_at([2.0, 15.0]).tolist()
    [[2.0, 0.0], [1.0, 0.0]]
    """

    vertices: FloatArray
    cumulative: FloatArray
    length: float
    source_error: float = 0.0
    curvature: FloatArray | None = None

    def __post_init__(self) -> None:
        v = frozen(self.vertices)
        c = frozen(self.cumulative)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
            msg = f"ClosedPath vertices must have shape (M, 2) with M >= 3 (got {v.shape})"
            raise ScenarioError(msg)
        if c.shape != (v.shape[0] + 1,) or c[0] != 0.0 or np.any(np.diff(c) <= 0):
            msg = (
                f"ClosedPath cumulative must be {v.shape[0] + 1} increasing arc lengths from 0 "
                f"(got shape {c.shape})"
            )
            raise ScenarioError(msg)
        if not np.all(np.isfinite(v)) or abs(float(self.length) - c[-1]) > 1e-9 * c[-1]:
            msg = (
                "ClosedPath vertices must be finite and length must equal cumulative[-1] "
                f"(got length {self.length}, cumulative[-1] {c[-1]})"
            )
            raise ScenarioError(msg)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "cumulative", c)
        object.__setattr__(self, "length", float(self.length))
        object.__setattr__(self, "source_error", float(self.source_error))
        if self.curvature is not None:
            k = frozen(self.curvature)
            if k.shape != (v.shape[0],):
                msg = f"ClosedPath curvature must have shape ({v.shape[0]},) (got {k.shape})"
                raise ScenarioError(msg)
            object.__setattr__(self, "curvature", k)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def _from_vertices(
        cls, vertices: FloatArray, source_error: float, curvature: FloatArray | None
    ) -> ClosedPath:
        cum = pl.cumulative_length(vertices)
        seg = np.diff(cum)
        if not np.all(seg > 0):
            # Waypoints that differ by less than rounding of the running arc length.
            i = int(np.flatnonzero(~(seg > 0))[0])
            msg = (
                f"path vertices {i} and {(i + 1) % seg.size} are too close to tell apart "
                f"({vertices[i].tolist()} and {vertices[(i + 1) % seg.size].tolist()}); "
                "merge them or move them apart"
            )
            raise ScenarioError(msg)
        return cls(vertices, cum, float(cum[-1]), source_error, curvature)

    @classmethod
    def polyline(cls, waypoints: ArrayLike) -> ClosedPath:
        """A closed polyline through user waypoints (the last one joins the first).

        Consecutive duplicate waypoints and a repeated closing waypoint are dropped. The
        curvature is 0 on every segment; corners are kinks (a heading jump, not an arc), so
        ``curvature`` is ``None`` and :meth:`curvature_at` returns 0 everywhere.

        Parameters
        ----------
        waypoints : array_like, shape (M, 2)
            Waypoints in metres.

        Raises
        ------
        ScenarioError
            Fewer than 3 distinct waypoints, non-finite values or a wrong shape.

        Examples
        --------
        >>> ClosedPath.polyline([[0, 0], [1, 0], [1, 0]])
        Traceback (most recent call last):
        ...
        persimon.errors.ScenarioError: path needs at least 3 distinct waypoints (got 2); \
give the corners of a closed loop (the last one joins the first)
        """
        v = _distinct_loop(waypoints, "waypoints")
        return cls._from_vertices(v, 0.0, None)

    @classmethod
    def circle(cls, center: ArrayLike, radius: float, *, tolerance: float = 1e-3) -> ClosedPath:
        """A circle travelled counterclockwise from ``center + (radius, 0)``.

        The polyline is the inscribed regular ``n``-gon with the fewest sides whose sagitta
        ``R (1 - cos(π / n))`` (its exact distance to the circle) is at most ``tolerance``;
        that sagitta is ``source_error``. At least 8 sides are used.

        Parameters
        ----------
        center : array_like, shape (2,)
            Centre in metres.
        radius : float
            Radius in metres, > 0.
        tolerance : float, default 1e-3
            Largest allowed distance between polyline and circle, metres, > 0.

        Examples
        --------
        >>> p = ClosedPath.circle([0, 0], 10.0, tolerance=0.01)
        >>> p.vertices.shape[0], round(p.source_error, 5)     # 10 (1 - cos(π / 71))
        (71, 0.00979)
        >>> round(p.length, 3), round(2 * np.pi * 10, 3)     # the inscribed 71-gon is shorter
        (62.811, 62.832)
        """
        c = _xy(center, "circle center")
        r = _positive(radius, "circle radius", MIN_SIZE)
        tol = _positive(tolerance, "circle tolerance")
        n = max(8, _circle_count(r, tol, 2.0 * math.pi, "circle"))
        ang = 2.0 * math.pi * np.arange(n) / n
        v = c + r * np.column_stack((np.cos(ang), np.sin(ang)))
        err = r * (1.0 - math.cos(math.pi / n))
        return cls._from_vertices(v, err, np.full(n, 1.0 / r))

    @classmethod
    def ellipse(
        cls,
        center: ArrayLike,
        a: float,
        b: float,
        angle: float = 0.0,
        *,
        tolerance: float = 1e-3,
    ) -> ClosedPath:
        """An ellipse with semi-axes ``a`` (along ``angle``) and ``b``, counterclockwise.

        Starts at the end of the ``a`` axis, ``center + a (cos angle, sin angle)``. Sampled by
        :func:`~persimon.geometry._smooth.sample_curve`: the four vertices of the ellipse are
        knots, so the curvature is monotone on each piece and ``source_error`` is a strict
        bound ``≤ tolerance``.

        Parameters
        ----------
        center : array_like, shape (2,)
            Centre in metres.
        a, b : float
            Semi-axes in metres, > 0.
        angle : float, default 0
            Direction of the ``a`` axis, radians from the x axis.
        tolerance : float, default 1e-3
            Largest allowed distance between polyline and ellipse, metres, > 0.

        Examples
        --------
        >>> p = ClosedPath.ellipse([0, 0], 2.0, 1.0, tolerance=1e-4)
        >>> round(p.length, 3)        # Ramanujan: π (3(a+b) - sqrt((3a+b)(a+3b))) = 9.688
        9.688
        """
        c = _xy(center, "ellipse center")
        ra = _positive(a, "ellipse a", MIN_SIZE)
        rb = _positive(b, "ellipse b", MIN_SIZE)
        tol = _positive(tolerance, "ellipse tolerance")
        R = _rotation(_angle(angle, "ellipse angle"))

        def curve(t: FloatArray, order: int) -> FloatArray:
            ct, st = np.cos(t), np.sin(t)
            if order == 0:
                local = np.stack((ra * ct, rb * st), axis=-1)
                return np.asarray(c + local @ R.T)
            if order == 1:
                local = np.stack((-ra * st, rb * ct), axis=-1)
            else:
                local = np.stack((-ra * ct, -rb * st), axis=-1)
            return np.asarray(local @ R.T)

        knots = np.linspace(0.0, 2.0 * math.pi, 5)
        v, k, err = sample_curve(curve, knots, tol, "ellipse")
        return cls._from_vertices(v, err, k)

    @classmethod
    def rounded_rectangle(
        cls,
        center: ArrayLike,
        width: float,
        height: float,
        corner_radius: float,
        angle: float = 0.0,
        *,
        tolerance: float = 1e-3,
    ) -> ClosedPath:
        """A rectangle with circular corners, counterclockwise from the middle of its bottom edge.

        Each quarter-circle corner is sampled with the fewest equal chords whose sagitta
        ``r (1 - cos(φ / 2))`` is at most ``tolerance`` (straight edges are exact), and that
        sagitta is ``source_error``. The curvature jumps from 0 to ``1/r`` where an edge meets
        a corner; the vertex there gets ``1/(2r)`` and the edges get one extra vertex one chord
        length from each corner (curvature 0), so :meth:`curvature_at` is 0 along edges except
        within one chord of a corner.

        Parameters
        ----------
        center : array_like, shape (2,)
            Centre in metres.
        width, height : float
            Side lengths in metres (``width`` along ``angle``), > 0.
        corner_radius : float
            Corner radius in metres, ``0 <= corner_radius <= min(width, height) / 2`` (0 is a
            sharp rectangle).
        angle : float, default 0
            Rotation of the rectangle, radians.
        tolerance : float, default 1e-3
            Largest allowed distance between polyline and curve, metres, > 0.

        Examples
        --------
        >>> p = ClosedPath.rounded_rectangle([0, 0], 4.0, 2.0, 0.5, tolerance=1e-4)
        >>> round(p.length, 3)        # 2 (4 - 1) + 2 (2 - 1) + 2 π 0.5 = 11.1416, chords shorter
        11.141
        """
        c = _xy(center, "rounded rectangle center")
        w = _positive(width, "rounded rectangle width", MIN_SIZE)
        h = _positive(height, "rounded rectangle height", MIN_SIZE)
        tol = _positive(tolerance, "rounded rectangle tolerance")
        r = float(corner_radius)
        if not (math.isfinite(r) and 0.0 <= r <= 0.5 * min(w, h)):
            msg = (
                "rounded rectangle corner_radius must be between 0 and min(width, height) / 2 "
                f"= {0.5 * min(w, h)} m (got {corner_radius})"
            )
            raise ScenarioError(msg)
        n = (
            _circle_count(r, tol, 0.5 * math.pi, "rounded rectangle", MAX_VERTICES // 4)
            if r > 0
            else 0
        )
        step = 2.0 * r * math.sin(0.25 * math.pi / n) if n else 0.0
        hw, hh = 0.5 * w, 0.5 * h
        # Corner centres and start angles, counterclockwise from the bottom-right corner.
        corners = [
            ((hw - r, -hh + r), -0.5 * math.pi),
            ((hw - r, hh - r), 0.0),
            ((-hw + r, hh - r), 0.5 * math.pi),
            ((-hw + r, -hh + r), math.pi),
        ]
        pts: list[FloatArray] = []
        kap: list[FloatArray] = []
        junction = 0.5 / r if r > 0 else 0.0
        eps = 1e-12 * max(w, h)

        def add(xy: ArrayLike, k: ArrayLike) -> None:
            pts.append(np.atleast_2d(np.asarray(xy, dtype=np.float64)))
            kap.append(np.atleast_1d(np.asarray(k, dtype=np.float64)))

        def edge(a: tuple[float, float], b: tuple[float, float], ka: float, ramp_a: bool) -> None:
            add(a, ka)
            e = math.dist(a, b)
            if r == 0 or e <= eps:
                return
            d = min(step, e / 3.0)
            ux, uy = (b[0] - a[0]) / e, (b[1] - a[1]) / e
            if ramp_a:
                add((a[0] + d * ux, a[1] + d * uy), 0.0)
            add((b[0] - d * ux, b[1] - d * uy), 0.0)

        start = (0.0, -hh)
        prev, prev_k, ramp = start, 0.0, False
        for (cx, cy), a0 in corners:
            first = (cx + r * math.cos(a0), cy + r * math.sin(a0))
            # Between two corners with no edge the curvature does not jump: 1/r, not 1/(2r).
            joined = r > 0 and math.dist(prev, first) <= eps
            edge(prev, first, 1.0 / r if joined else prev_k, ramp)
            if n:
                phi = a0 + 0.5 * math.pi * np.arange(n) / n
                arc_k = np.full(n, 1.0 / r)
                arc_k[0] = 1.0 / r if joined else junction
                add(np.column_stack((cx + r * np.cos(phi), cy + r * np.sin(phi))), arc_k)
            end = a0 + 0.5 * math.pi
            prev, prev_k, ramp = (cx + r * math.cos(end), cy + r * math.sin(end)), junction, True
        # Last half of the bottom edge, back to the start (not repeated).
        if r > 0 and math.dist(prev, start) > eps:
            add(prev, prev_k)
            e = math.dist(prev, start)
            d = min(step, e / 3.0)
            add((prev[0] + d * (start[0] - prev[0]) / e, prev[1]), 0.0)
        elif r == 0:
            add(prev, 0.0)
        v, k = np.concatenate(pts), np.concatenate(kap)
        # Edges of zero length (corner_radius = height / 2, say) leave coincident vertices
        # (equal up to rounding); keep the first of each run, with the run's largest curvature.
        keep = np.ones(v.shape[0], dtype=bool)
        keep[1:] = np.hypot(*(v[1:] - v[:-1]).T) > eps
        k = np.maximum.reduceat(k, np.flatnonzero(keep))
        v = v[keep]
        while v.shape[0] > 1 and math.dist(tuple(v[-1]), tuple(v[0])) <= eps:
            k[0] = max(k[0], k[-1])
            v, k = v[:-1], k[:-1]
        v = c + v @ _rotation(_angle(angle, "rounded rectangle angle")).T
        err = r * (1.0 - math.cos(0.25 * math.pi / n)) if n else 0.0
        return cls._from_vertices(v, err, k if r > 0 else None)

    @classmethod
    def spline(cls, control_points: ArrayLike, *, tolerance: float = 1e-3) -> ClosedPath:
        """A smooth closed curve through control points: periodic cubic spline, arc-length sampled.

        The interpolant is :class:`scipy.interpolate.CubicSpline` with ``bc_type='periodic'`` in
        the chord-length parameter (cumulative distance between control points), so it passes
        through every control point with continuous curvature. It is sampled with the control
        points as knots, pieces refined (split in equal parameter steps) until
        ``κ̂ h² / 8 ≤ tolerance`` for each piece (``h`` its arc length, ``κ̂`` the largest
        curvature among 17 samples of it). ``source_error`` is the largest such value. The
        path is arc-length parametrised:
        ``s`` is the length along the polyline, which is shorter than the curve's by at most
        ``κ² h³ / 24`` per piece.

        Parameters
        ----------
        control_points : array_like, shape (M, 2)
            Points the curve passes through, in order, metres (a repeated closing point is
            dropped); at least 3 distinct.
        tolerance : float, default 1e-3
            Largest allowed distance between polyline and spline, metres, > 0.

        Examples
        --------
        >>> sq = [[1, 0], [0, 1], [-1, 0], [0, -1]]
        >>> p = ClosedPath.spline(sq, tolerance=1e-3)
        >>> p.source_error <= 1e-3, p.vertices[0].tolist()
        (True, [1.0, 0.0])
        """
        P = _distinct_loop(control_points, "control points")
        tol = _positive(tolerance, "spline tolerance")
        closed = np.vstack((P, P[:1]))
        chord = np.hypot(*np.diff(closed, axis=0).T)
        if chord.sum() < MIN_SIZE:
            msg = (
                f"control points span only {chord.sum():g} m; a spline path must be at least "
                f"{MIN_SIZE:g} m long"
            )
            raise ScenarioError(msg)
        if np.any(chord <= 1e-9 * chord.sum()):
            i = int(np.argmin(chord))
            msg = (
                f"control points {i} and {(i + 1) % P.shape[0]} are {chord[i]:g} m apart, too "
                "close for a spline through them; merge them or move them apart"
            )
            raise ScenarioError(msg)
        # Collinear control points give a spline that runs out and back along one line and
        # overshoots the end points where its velocity passes through zero: the curvature
        # samples see a straight line (κ = 0), so no error bound could be stated truly.
        spread = np.linalg.svd(P - P.mean(axis=0), compute_uv=False)
        if spread[1] <= 1e-12 * spread[0]:  # rounding level; nearer ones meet MIN_RADIUS
            msg = (
                "control points all lie on one straight line: a closed spline through them "
                "doubles back on itself; give control points that enclose an area"
            )
            raise ScenarioError(msg)
        # scipy.interpolate (with scipy.optimize under it) costs ~0.1 s to import: only spline
        # paths pay for it (docs/performance.md, start-up).
        from scipy.interpolate import CubicSpline

        t = np.concatenate(([0.0], np.cumsum(chord)))
        cs = CubicSpline(t, closed, bc_type="periodic")
        period = float(t[-1])

        def curve(tt: FloatArray, order: int) -> FloatArray:
            return np.asarray(cs(np.mod(tt, period) if order == 0 else tt, order))

        v, k, err = sample_curve(curve, t, tol, "spline")
        return cls._from_vertices(v, err, k)

    # ------------------------------------------------------------------ queries
    @property
    def n_vertices(self) -> int:
        """Number of vertices ``M`` (= number of segments)."""
        return int(self.vertices.shape[0])

    def segments(self) -> FloatArray:
        """Segments as an ``(M, 2, 2)`` array: ``segments()[k] = [start, end]``, metres.

        Examples
        --------
        >>> ClosedPath.polyline([[0, 0], [1, 0], [0, 1]]).segments()[2].tolist()
        [[0.0, 1.0], [0.0, 0.0]]
        """
        return np.stack((self.vertices, np.roll(self.vertices, -1, axis=0)), axis=1)

    def point_at(self, s: ArrayLike) -> FloatArray:
        """Position at arc length ``s`` (metres, modulo ``L``), shape ``s.shape + (2,)``."""
        return pl.point_at(self.vertices, self.cumulative, s)

    def tangent_at(self, s: ArrayLike) -> FloatArray:
        """Unit direction of travel at ``s``, shape ``s.shape + (2,)`` (outgoing at a vertex)."""
        return pl.tangent_at(self.vertices, self.cumulative, s)

    def heading_at(self, s: ArrayLike) -> FloatArray:
        """Heading at ``s``, radians in (-π, π] (outgoing segment at a vertex)."""
        return pl.heading_at(self.vertices, self.cumulative, s)

    def curvature_at(self, s: ArrayLike) -> FloatArray:
        """Signed curvature of the smooth source at ``s``, 1/m (positive turning left).

        Linear interpolation of the per-vertex ``curvature`` along the segment; 0 everywhere
        for a user polyline (its corners are kinks, not arcs).

        Examples
        --------
        >>> float(ClosedPath.circle([0, 0], 2.0).curvature_at(1.0))
        0.5
        """
        s_arr = np.asarray(s, dtype=np.float64)
        if self.curvature is None:
            return np.zeros(s_arr.shape)
        k, off = pl.locate(self.cumulative, s_arr)
        frac = off / np.diff(self.cumulative)[k]
        kap = self.curvature
        return np.asarray((1.0 - frac) * kap[k] + frac * kap[(k + 1) % kap.size])

    def reversed(self) -> ClosedPath:
        """The same loop travelled the other way, starting at the same point (vertex 0).

        Arc length ``s`` on the reversed path is ``L - s`` on this one; curvature changes sign.

        Examples
        --------
        >>> p = ClosedPath.polyline([[0, 0], [3, 0], [3, 4]])
        >>> p.reversed().vertices.tolist()
        [[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]]
        """
        order = np.concatenate(([0], np.arange(self.n_vertices - 1, 0, -1)))
        seg = np.diff(self.cumulative)
        # Reuse the segment lengths (reversed) so the two parametrisations agree exactly.
        cum = np.concatenate(([0.0], np.cumsum(seg[::-1])))
        kap = None if self.curvature is None else -self.curvature[order]
        return ClosedPath(self.vertices[order], cum, float(cum[-1]), self.source_error, kap)

    def shifted(self, s0: float) -> ClosedPath:
        """The same loop with arc length 0 moved to ``s0`` on this path.

        A vertex is inserted at ``s0`` unless one is already there; ``s`` on the new path is
        ``s0 + s`` (mod ``L``) on this one, up to rounding.

        Examples
        --------
        >>> p = ClosedPath.polyline([[0, 0], [4, 0], [4, 3], [0, 3]])
        >>> p.shifted(5.0).vertices.tolist()
        [[4.0, 1.0], [4.0, 3.0], [0.0, 3.0], [0.0, 0.0], [4.0, 0.0]]
        """
        s = float(pl.wrap(s0, self.length))
        k, off = pl.locate(self.cumulative, s)
        k0, off0 = int(k), float(off)
        # Snap to a vertex closer than rounding, rather than create a zero-length segment.
        snap = 1e-12 * self.length
        if off0 <= snap:
            off0 = 0.0
        elif self.cumulative[k0 + 1] - s <= snap:
            k0, off0 = (k0 + 1) % self.n_vertices, 0.0
        idx = (np.arange(self.n_vertices) + k0) % self.n_vertices
        v = self.vertices[idx]
        kap = None if self.curvature is None else self.curvature[idx]
        if off0 > 0.0:
            p = self.point_at(s)
            v = np.vstack((p, v[1:], v[:1]))
            if kap is not None:
                kap = np.concatenate(([float(self.curvature_at(s))], kap[1:], kap[:1]))
        return ClosedPath._from_vertices(v, self.source_error, kap)
