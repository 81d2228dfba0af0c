"""Sampling smooth closed curves into arc-length polylines with a stated error bound.

The bound.  Let a curve piece between two consecutive samples have arc length ``h`` and
curvature at most ``κ`` in absolute value.  With ``σ`` the arc length from the first sample,
``g(σ) = c(σ) - c_0 - (σ / h)(c_1 - c_0)`` (curve point minus the chord point at the same
fraction) vanishes at both ends and ``|g''| = |c''| = |κ(σ)| ≤ κ``, so every component of
``g`` along any unit vector is at most ``κ σ (h - σ) / 2 ≤ κ h² / 8``.  Hence each curve point
is within ``κ h² / 8`` of a chord point and vice versa: the (Fréchet, hence Hausdorff)
distance between the piece and its chord is at most ``κ h² / 8``.

:func:`sample_curve` refines pieces until ``κ̂ h² / 8 ≤ tolerance`` for every piece, with
``κ̂`` the largest ``|κ|`` among 17 parameter samples of the piece (the exact maximum when the
curvature is monotone on the piece, as it is for an ellipse between its vertices, which are
always knots).  The largest ``κ̂ h² / 8`` is reported as the polyline's ``source_error``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from persimon.errors import ScenarioError

__all__ = ["MAX_VERTICES", "MIN_RADIUS", "sample_curve"]

FloatArray = NDArray[np.float64]
Curve = Callable[[FloatArray, int], FloatArray]


@functools.cache
def _gauss_legendre() -> tuple[FloatArray, FloatArray]:
    """5-point Gauss–Legendre nodes and weights on [0, 1]: exact for polynomials of degree 9,
    far more than enough for the speed |c'(t)| of a cubic or an ellipse over a fine-grid cell.

    Computed on first use: ``numpy.polynomial`` takes ~3 ms to import, and only smooth paths
    (ellipses, splines) need it, not every process that imports the geometry.
    """
    x, w = np.polynomial.legendre.leggauss(5)
    return 0.5 * (x + 1.0), 0.5 * w


_GRID_PER_KNOT = 32  # fine grid for the arc-length table
_SUBSAMPLES = 16  # curvature samples per piece (17 points with both ends)
#: Smallest radius of curvature a smooth path may have, metres.
MIN_RADIUS = 1e-6
#: Largest number of vertices a smooth path may be sampled into.
MAX_VERTICES = 2_000_000


def _speed(curve: Curve, t: FloatArray) -> FloatArray:
    d = curve(t, 1)
    return np.asarray(np.hypot(d[..., 0], d[..., 1]))


def _curvature(curve: Curve, t: FloatArray) -> FloatArray:
    d1 = curve(t, 1)
    d2 = curve(t, 2)
    cross = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    return np.asarray(cross / np.hypot(d1[..., 0], d1[..., 1]) ** 3)


def _check_sharpness(kappa: FloatArray, what: str) -> None:
    """Refuse near-cusps: turns sharper than MIN_RADIUS, which no robot can follow."""
    k = float(np.max(kappa)) if kappa.size else 0.0
    if not k * MIN_RADIUS <= 1.0:  # also catches NaN and inf (a real cusp)
        radius = 1.0 / k if k > 0 and np.isfinite(k) else 0.0
        msg = (
            f"{what} has a turn of radius {radius:.3g} m, sharper than {MIN_RADIUS:g} m "
            "(a near-cusp: the curve doubles back); move the control points apart or use "
            "a polyline"
        )
        raise ScenarioError(msg)


def sample_curve(
    curve: Curve, knots: FloatArray, tolerance: float, what: str
) -> tuple[FloatArray, FloatArray, float]:
    """Sample a closed parametric curve so the polyline is within ``tolerance`` of it.

    Parameters
    ----------
    curve : callable ``(t, order) -> (..., 2)``
        Position (order 0) and its first and second derivatives with respect to ``t``.
    knots : ndarray, shape (K + 1,)
        Increasing parameter values from the start to the end of one period; they always become
        vertices (the curve need only be smooth between knots).
    tolerance : float
        Largest allowed distance between the polyline and the curve, metres.
    what : str
        Name of the curve for error messages.

    Returns
    -------
    vertices : ndarray, shape (M, 2)
        Samples of the curve, metres (the end of the period is not repeated).
    curvature : ndarray, shape (M,)
        Signed curvature of the curve at each vertex, 1/m (positive turning left).
    bound : float
        The stated error bound ``max κ̂ h² / 8`` over all pieces, metres (``≤ tolerance``).
    """
    knots = np.asarray(knots, dtype=np.float64)
    # Fine grid and arc-length table S(t) at its nodes.
    frac = np.arange(_GRID_PER_KNOT) / _GRID_PER_KNOT
    tg = (knots[:-1, None] + frac[None, :] * np.diff(knots)[:, None]).ravel()
    tg = np.append(tg, knots[-1])
    dt = np.diff(tg)
    gl_x, gl_w = _gauss_legendre()
    nodes = tg[:-1, None] + gl_x[None, :] * dt[:, None]
    cell_len = (_speed(curve, nodes) @ gl_w) * dt
    Sg = np.concatenate(([0.0], np.cumsum(cell_len)))

    def arclen(t: FloatArray) -> FloatArray:
        i = np.clip(np.searchsorted(tg, t, side="right") - 1, 0, tg.size - 2)
        step = t - tg[i]
        pts = tg[i][:, None] + gl_x[None, :] * step[:, None]
        return np.asarray(Sg[i] + (_speed(curve, pts) @ gl_w) * step)

    # Fail fast when the tolerance is out of reach: the fewest pieces any sampling can use is
    # about ∫ sqrt(|κ| / (8 tol)) ds; estimated from below with the smaller curvature at the
    # two ends of each fine-table cell.
    kg = np.abs(_curvature(curve, tg))
    _check_sharpness(kg, what)
    with np.errstate(over="ignore", invalid="ignore"):
        need = float(np.sum(np.sqrt(np.minimum(kg[:-1], kg[1:]) / (8.0 * tolerance)) * cell_len))
    if not need <= MAX_VERTICES:
        msg = (
            f"{what} needs more than {MAX_VERTICES} vertices to stay within the tolerance "
            f"{tolerance} m; use a larger tolerance"
        )
        raise ScenarioError(msg)
    tk = knots.copy()
    rounds = 0
    sub = np.linspace(0.0, 1.0, _SUBSAMPLES + 1)
    while True:
        S = arclen(tk)
        h = np.diff(S)
        ts = tk[:-1, None] + sub[None, :] * np.diff(tk)[:, None]
        kmax = np.max(np.abs(_curvature(curve, ts)), axis=1)
        err = kmax * h**2 / 8.0
        _check_sharpness(kmax, what)
        bad = err > tolerance
        if not np.any(bad):
            break
        # Split a failing piece into k pieces: the bound scales with h²,
        # so k = ceil(sqrt(err / tol)) pieces would do if κ̂ stayed the same; 10 % extra
        # absorbs the change of κ̂ on the sub-pieces, and the loop re-checks anyway. At most
        # 16 per round, so refinement concentrates where the curvature is (a thin ellipse's
        # tips) instead of spreading one tip's κ̂ over a whole quarter.
        ratio = np.minimum(err, 1e6 * tolerance) / tolerance  # no overflow for tiny tol
        k = np.where(bad, np.minimum(np.ceil(np.sqrt(ratio) * 1.1), 16.0), 1.0).astype(np.intp)
        rounds += 1
        if int(k.sum()) > MAX_VERTICES or rounds > 200:
            msg = (
                f"{what} needs more than {MAX_VERTICES} vertices to stay within the tolerance "
                f"{tolerance} m; use a larger tolerance"
            )
            raise ScenarioError(msg)
        piece = np.repeat(np.arange(k.size), k)
        j = np.arange(piece.size) - np.repeat(np.cumsum(k) - k, k)
        # Equal parameter steps: robust where the speed |c'| varies wildly inside a fine-table
        # cell (a thin ellipse's tip), where inverting the table would misplace samples.
        t_new = tk[piece] + (j / k[piece]) * np.diff(tk)[piece]
        tk = np.append(t_new, tk[-1])
    t_vert = tk[:-1]
    return curve(t_vert, 0), _curvature(curve, t_vert), float(np.max(err))
