"""Bases for the slowness ``1/v(s) = Σ_j α_j β_j(s)`` (theory §3).

* ``rectangular``: ``count`` equal cells, ``β_j = 1[S_j]``.
* ``aligned``: cells cut at every endpoint of every coverage arc of the robot and at every
  speed-limit breakpoint. On these cells the time spent in each cell is all that matters, so
  the LPs are optimal over *all* position-dependent controllers. Endpoints closer than
  ``merge_tolerance`` metres to a kept breakpoint are dropped (cells shorter than that merge into
  a neighbour); each dropped endpoint moves an arc end by less than the tolerance, so the
  optimum can fall short of the true one by at most the change in ``τ/T`` such a shift causes.
* ``bspline``: ``count`` periodic uniform B-splines of ``degree`` d on ``[0, L]``. They are a
  non-negative partition of unity, so coefficient boxes ``max 1/v_max <= α_j <= min 1/v_min``
  (over each support) keep the smooth speed inside the limits everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import frozen, unique
from persimon._sparse import Csr
from persimon.controllers._overlap import (
    ArcsLike,
    gather_points,
    interval_overlap,
    interval_pieces,
    point_overlap,
)
from persimon.controllers._problem import RobotProblem
from persimon.errors import InputError
from persimon.motion import SpeedProfile

__all__ = ["Basis", "aligned_cells", "build_basis", "limit_bounds", "quadrature_cell_times"]

FloatArray = NDArray[np.float64]

#: Fine cells per B-spline knot interval in the piecewise-constant rendering.
RENDER_SUBDIVISIONS = 16


def limit_bounds(
    lo: ArrayLike, hi: ArrayLike, robot: RobotProblem
) -> tuple[FloatArray, FloatArray]:
    """Slowness bounds that hold on every interval ``[lo_k, hi_k)`` (s/m).

    Returns ``(max 1/v_max, min 1/v_min)`` over the limit pieces each interval overlaps with
    positive length; the upper bound is ``inf`` where ``v_min = 0``.
    """
    lo_a = np.asarray(lo, dtype=np.float64)
    owner, piece, _, _ = interval_pieces(lo_a, hi, robot.limit_breakpoints, robot.length)
    with np.errstate(divide="ignore"):
        inv_min = np.where(
            robot.v_min > 0, 1.0 / np.where(robot.v_min > 0, robot.v_min, 1.0), np.inf
        )
    inv_max = 1.0 / robot.v_max
    low = np.zeros(lo_a.size)
    up = np.full(lo_a.size, np.inf)
    np.maximum.at(low, owner, inv_max[piece])
    np.minimum.at(up, owner, inv_min[piece])
    return low, up


def aligned_cells(
    arcs_list: list[ArcsLike], mandatory: ArrayLike, length: float, merge_tolerance: float
) -> FloatArray:
    """Breakpoints at every arc endpoint (mod ``L``) plus ``mandatory`` ones, merged.

    Sorted cuts whose successive gaps are all below ``merge_tolerance`` form a cluster. A
    cluster holding a ``mandatory`` cut (the speed-limit breakpoints, including 0 and ``L``)
    keeps its mandatory cuts only; any other cluster is represented by its first cut. Kept cuts
    are exact arc endpoints, never rounded.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> a = SimpleNamespace(start=[1.0, 3.5], end=[2.0, 4.5], length=4.0)
    >>> aligned_cells([a], [0.0, 4.0], 4.0, 1e-9).tolist()
    [0.0, 0.5, 1.0, 2.0, 3.5, 4.0]
    """
    L = float(length)
    must = unique(np.asarray(mandatory, dtype=np.float64))
    ends = [np.asarray(a.start, dtype=np.float64) for a in arcs_list]
    ends += [np.asarray(a.end, dtype=np.float64) for a in arcs_list]
    cand = np.mod(np.concatenate(ends) if ends else np.zeros(0), L)
    cand = cand[(cand > 0) & (cand < L)]
    cuts = np.concatenate((must, cand))
    is_must = np.concatenate((np.ones(must.size, dtype=bool), np.zeros(cand.size, dtype=bool)))
    order = np.lexsort((~is_must, cuts))  # by position, mandatory first at equal positions
    cuts, is_must = cuts[order], is_must[order]
    tol = max(float(merge_tolerance), 0.0)
    new_cluster = np.concatenate(([True], np.diff(cuts) >= tol if tol > 0 else np.diff(cuts) > 0))
    cluster = np.cumsum(new_cluster) - 1
    has_must = np.zeros(int(cluster[-1]) + 1, dtype=bool)
    np.logical_or.at(has_must, cluster, is_must)
    keep = np.where(has_must[cluster], is_must, new_cluster)
    out = unique(cuts[keep])
    out[-1] = L
    return out


@lru_cache(maxsize=16)
def _cardinal_antiderivative(degree: int) -> Any:
    # scipy.interpolate costs ~0.1 s to import: only B-spline bases pay for it.
    from scipy.interpolate import BSpline

    element = BSpline.basis_element(np.arange(degree + 2, dtype=np.float64), extrapolate=False)
    return element.antiderivative()


def _cardinal_integral(u: FloatArray, degree: int) -> FloatArray:
    """``∫_{-∞}^{u} N_d`` of the cardinal B-spline on knots ``0..d+1`` (0 below, 1 above)."""
    anti = _cardinal_antiderivative(degree)
    top = float(degree + 1)
    c0 = float(anti(0.0))
    c1 = float(anti(top))
    return np.asarray((anti(np.clip(u, 0.0, top)) - c0) / (c1 - c0), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class Basis:
    """A basis for one robot's slowness, with its integrals and coefficient bounds.

    Attributes
    ----------
    kind : str
        ``rectangular``, ``aligned`` or ``bspline``.
    length : float
        Path length ``L`` (m).
    knots : ndarray, shape (J + 1,)
        Cell breakpoints (cells) or the uniform knots ``0, h, ..., L`` (bspline).
    degree : int
        0 for cells, ``d`` for B-splines.
    Lambda : ndarray, shape (J,)
        ``Λ_j = ∫ β_j ds`` (m).
    lower, upper : ndarray, shape (J,)
        Box bounds on the coefficients ``α_j`` (s/m); ``upper`` is ``inf`` where ``v_min = 0``.
    render_breakpoints : ndarray
        Cells of the piecewise-constant rendering (equal to ``knots`` for cell bases).
    """

    kind: str
    length: float
    knots: FloatArray
    degree: int
    Lambda: FloatArray
    lower: FloatArray
    upper: FloatArray
    render_breakpoints: FloatArray

    @property
    def size(self) -> int:
        """Number of coefficients ``J``."""
        return int(self.Lambda.size)

    @property
    def is_cells(self) -> bool:
        """True for piecewise-constant bases (rectangular, aligned)."""
        return self.kind != "bspline"

    def integrate(self, lo: ArrayLike, hi: ArrayLike) -> Csr:
        """``∫_{[lo_k, hi_k)} β_j ds`` for periodic intervals, shape (K, J), metres."""
        if self.is_cells:
            return interval_overlap(lo, hi, self.knots, self.length)
        lo_a = np.asarray(lo, dtype=np.float64).ravel()
        # One piece per knot interval keeps each evaluation on a short, exact stretch.
        owner, _, x, y = interval_pieces(lo_a, hi, self.knots, self.length)
        n = self.size
        h = self.length / n
        d = self.degree
        rows: list[NDArray[np.intp]] = []
        cols: list[NDArray[np.intp]] = []
        vals: list[FloatArray] = []
        # The piece [x, y) lies in knot interval i; only β_{i-d..i} (mod n) are non-zero there.
        cell = np.clip(np.floor(0.5 * (x + y) / h).astype(np.intp), 0, n - 1)
        for off in range(d + 1):
            j = np.mod(cell - off, n)
            u = j * h
            # Periodic copy: the support of β_j may wrap past L, so also try u - L.
            v = np.zeros(x.size)
            for shift in (0.0, -self.length):
                v += _cardinal_integral((y - u - shift) / h, d) - _cardinal_integral(
                    (x - u - shift) / h, d
                )
            rows.append(owner)
            cols.append(j)
            vals.append(h * v)
        out = Csr.from_coo(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals),
                           (lo_a.size, n))
        data = np.where(np.abs(out.data) < 1e-15 * h, 0.0, out.data)
        return Csr(data, out.indices, out.indptr, out.shape).eliminate_zeros()

    def phi(self, arcs: ArcsLike) -> Csr:
        """``Φ_j(q) = ∫_{F(q)} β_j ds``, shape (N, J), metres."""
        if self.is_cells:
            return point_overlap(arcs, self.knots)
        return gather_points(arcs, self.integrate(arcs.start, arcs.end))

    def evaluate(self, coefficients: ArrayLike, s: ArrayLike) -> FloatArray:
        """The slowness ``Σ_j α_j β_j(s)`` (s/m) at arc lengths ``s`` (periodic)."""
        a = np.asarray(coefficients, dtype=np.float64)
        sw = np.mod(np.asarray(s, dtype=np.float64), self.length)
        if self.is_cells:
            j = np.clip(np.searchsorted(self.knots, sw, side="right") - 1, 0, a.size - 1)
            return a[j]
        n, d = self.size, self.degree
        h = self.length / n
        t = h * np.arange(-d, n + d + 1, dtype=np.float64)
        c = a[np.mod(np.arange(-d, n), n)]
        from scipy.interpolate import BSpline

        return np.asarray(BSpline(t, c, d, extrapolate=False)(sw), dtype=np.float64)

    def render(self, coefficients: ArrayLike) -> SpeedProfile:
        """The piecewise-constant profile a robot executes.

        Cells: ``v_j = 1/α_j``. B-splines: on each fine cell of ``render_breakpoints`` the
        speed whose traversal time equals that of the smooth profile (its mean slowness), so
        the period is exact and every fine-cell speed stays inside the limits.
        """
        a = np.asarray(coefficients, dtype=np.float64)
        b = self.render_breakpoints
        if self.is_cells:
            return SpeedProfile(b, 1.0 / a)
        times = self.integrate(b[:-1], b[1:]) @ a
        return SpeedProfile(b, np.diff(b) / times)


def quadrature_cell_times(basis: Basis, coefficients: ArrayLike) -> FloatArray:
    """Traversal time of every rendering cell by Gauss–Legendre quadrature (a second method).

    Every rendering cell lies inside one knot interval, where the slowness is a polynomial of
    degree ``d``; ``d + 1`` Gauss nodes integrate it exactly up to rounding. This uses
    :meth:`Basis.evaluate` (scipy's B-spline evaluation) and not the antiderivatives behind
    :meth:`Basis.integrate`, so it checks them.
    """
    b = basis.render_breakpoints
    x, w = np.polynomial.legendre.leggauss(max(basis.degree + 1, 1))
    mid = 0.5 * (b[:-1] + b[1:])
    half = 0.5 * np.diff(b)
    s = mid[:, None] + half[:, None] * x[None, :]
    vals = basis.evaluate(coefficients, s.ravel()).reshape(s.shape)
    return np.asarray(half * (vals @ w), dtype=np.float64)


def build_basis(robot: RobotProblem) -> Basis:
    """The basis a robot's settings ask for, with exact ``Λ`` and coefficient bounds.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> arcs = SimpleNamespace(length=4.0, n_points=1, indptr=[0, 1], start=[1.0], end=[2.0])
    >>> r = RobotProblem.constant_limits("a", arcs, [1.0], 0.5, 2.0, basis="rectangular",
    ...                                  count=2)
    >>> b = build_basis(r)
    >>> b.knots.tolist(), b.Lambda.tolist(), b.lower.tolist(), b.upper.tolist()
    ([0.0, 2.0, 4.0], [2.0, 2.0], [0.5, 0.5], [2.0, 2.0])
    """
    L = robot.length
    if robot.basis == "rectangular":
        knots = np.linspace(0.0, L, robot.count + 1)
    elif robot.basis == "aligned":
        knots = aligned_cells([robot.arcs], robot.limit_breakpoints, L, robot.merge_tolerance)
    else:
        d = robot.degree
        if d < 0 or robot.count < d + 1:
            msg = (
                f"robots[{robot.index}].basis needs count >= degree + 1 for periodic "
                f"B-splines (got count {robot.count}, degree {d})"
            )
            raise InputError(msg)
        knots = np.linspace(0.0, L, robot.count + 1)
        h = L / robot.count
        lo = h * np.arange(robot.count)
        low, up = limit_bounds(lo, lo + (d + 1) * h, robot)
        fine = np.linspace(0.0, L, robot.count * RENDER_SUBDIVISIONS + 1)
        # Cutting the rendering at every arc endpoint makes it exact for everything the theory
        # uses (τ(q), T, window times): each fine cell lies inside or outside every arc and
        # keeps the smooth traversal time.
        ends = np.mod(
            np.concatenate(
                (
                    np.asarray(robot.arcs.start, dtype=np.float64),
                    np.asarray(robot.arcs.end, dtype=np.float64),
                )
            ),
            L,
        )
        render = unique(np.concatenate((fine, robot.limit_breakpoints, ends)))
        render = render[np.concatenate(([True], np.diff(render) > 1e-12 * L))]
        render[-1] = L
        return Basis(
            "bspline",
            L,
            frozen(knots),
            d,
            frozen(np.full(robot.count, h)),
            frozen(low),
            frozen(up),
            frozen(render),
        )
    knots[-1] = L
    low, up = limit_bounds(knots[:-1], knots[1:], robot)
    return Basis(
        robot.basis,
        L,
        frozen(knots),
        0,
        frozen(np.diff(knots)),
        frozen(low),
        frozen(up),
        frozen(knots),
    )
