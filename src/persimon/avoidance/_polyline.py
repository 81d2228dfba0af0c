"""Array helpers on closed polylines used by the avoidance package.

They work on a plain ``(M, 2)`` vertex array (segment ``k`` joins vertex ``k`` to vertex
``(k + 1) % M``), so zones and distances can be computed for any path object that exposes
``vertices``. Arc length starts at vertex 0; every ``s`` is taken modulo the length.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "as_vertices",
    "cumulative",
    "point_at",
    "segment_capsule_intervals",
    "segment_pair_intervals",
]

FloatArray = NDArray[np.float64]

#: Below this |coefficient| a linear constraint along a segment is treated as constant
#: (the segments are parallel or perpendicular to within rounding).
_FLAT = 1e-12


def as_vertices(path: object) -> FloatArray:
    """The ``(M, 2)`` float64 vertex array of a path object or array.

    Accepts anything with a ``vertices`` attribute (``persimon.geometry.ClosedPath``) or an
    array of shape ``(M, 2)``.
    """
    v = np.asarray(getattr(path, "vertices", path), dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 2:
        msg = f"a closed path needs an (M, 2) vertex array with M >= 2 (got shape {v.shape})"
        raise ValueError(msg)
    return v


def cumulative(vertices: ArrayLike) -> FloatArray:
    """Arc length at each vertex and at the return to vertex 0, shape (M + 1,), metres.

    Examples
    --------
    >>> cumulative([[0, 0], [3, 0], [3, 4]]).tolist()
    [0.0, 3.0, 7.0, 12.0]
    """
    v = np.asarray(vertices, dtype=np.float64)
    d = np.roll(v, -1, axis=0) - v
    return np.concatenate(([0.0], np.cumsum(np.hypot(d[:, 0], d[:, 1]))))


def point_at(vertices: ArrayLike, cum: ArrayLike, s: ArrayLike) -> FloatArray:
    """Point at arc length ``s`` (any shape, metres, modulo ``L``), shape ``s.shape + (2,)``.

    Examples
    --------
    >>> v = [[0, 0], [3, 0], [3, 4]]
    >>> np.round(point_at(v, cumulative(v), [1.5, 5.0, -1.0]), 12).tolist()
    [[1.5, 0.0], [3.0, 2.0], [0.6, 0.8]]
    """
    v = np.asarray(vertices, dtype=np.float64)
    c = np.asarray(cum, dtype=np.float64)
    L = float(c[-1])
    sw = np.mod(np.asarray(s, dtype=np.float64), L)
    sw = np.where(sw >= L, 0.0, sw)
    k = np.clip(np.searchsorted(c, sw, side="right") - 1, 0, c.size - 2)
    d = np.roll(v, -1, axis=0) - v
    seg = np.diff(c)
    frac = np.where(seg[k] > 0, (sw - c[k]) / np.where(seg[k] > 0, seg[k], 1.0), 0.0)
    out: FloatArray = v[k] + frac[..., None] * d[k]
    return out


def _slab(c0: FloatArray, c1: FloatArray, lo: float | FloatArray, hi: float | FloatArray
          ) -> tuple[FloatArray, FloatArray]:
    """Interval of ``u`` where ``lo <= c0 + c1 u <= hi`` (empty as lo > hi), elementwise."""
    flat = np.abs(c1) < _FLAT
    safe = np.where(flat, 1.0, c1)
    a = (lo - c0) / safe
    b = (hi - c0) / safe
    u0 = np.minimum(a, b)
    u1 = np.maximum(a, b)
    inside = (c0 >= lo) & (c0 <= hi)
    u0 = np.where(flat, np.where(inside, -np.inf, np.inf), u0)
    u1 = np.where(flat, np.where(inside, np.inf, -np.inf), u1)
    return u0, u1


def _disk(p: FloatArray, e: FloatArray, c: FloatArray, d: float) -> tuple[FloatArray, FloatArray]:
    """Interval of ``u`` where ``|p + u e - c| <= d`` (``e`` unit), elementwise."""
    w = p - c
    b = np.einsum("...i,...i->...", e, w)
    disc = b * b - (np.einsum("...i,...i->...", w, w) - d * d)
    root = np.sqrt(np.maximum(disc, 0.0))
    empty = disc <= 0.0
    return np.where(empty, np.inf, -b - root), np.where(empty, -np.inf, -b + root)


def segment_capsule_intervals(
    vertices_a: ArrayLike, vertices_b: ArrayLike, distance: float
) -> tuple[FloatArray, FloatArray]:
    """Per segment pair, the part of segment ``k`` of A within ``distance`` of segment ``k'`` of B.

    The set ``{u : dist(p_k + u e_k, segment k') <= d}`` is the intersection of a line with a
    convex capsule (segment ⊕ disk), hence one interval. The capsule is the union of the
    two end disks and the rectangle around the segment; the line meets each in an interval,
    and the union of those overlapping intervals is the wanted one.

    Parameters
    ----------
    vertices_a, vertices_b : array_like, shape (M, 2) and (M', 2)
        Closed polylines in metres.
    distance : float
        Capsule radius ``d`` in metres, > 0.

    Returns
    -------
    lo, hi : ndarray, shape (M, M')
        Distance along segment ``k`` of A (metres from vertex ``k``), clipped to the segment;
        the pair has no conflict where ``hi <= lo``.

    Examples
    --------
    Two crossing unit-square-ish segments: A runs along y = 0, B along x = 0.5 (distance 0.1).

    >>> a = [[0.0, 0.0], [1.0, 0.0], [1.0, -1.0], [0.0, -1.0]]
    >>> b = [[0.5, -0.5], [0.5, 0.5], [0.6, 0.5], [0.6, -0.5]]
    >>> lo, hi = segment_capsule_intervals(a, b, 0.1)
    >>> [round(float(lo[0, 0]), 12), round(float(hi[0, 0]), 12)]
    [0.4, 0.6]
    """
    va = np.asarray(vertices_a, dtype=np.float64)
    vb = np.asarray(vertices_b, dtype=np.float64)
    M, Mb = va.shape[0], vb.shape[0]
    ka, kb = np.repeat(np.arange(M), Mb), np.tile(np.arange(Mb), M)
    ea, eb = np.roll(va, -1, axis=0), np.roll(vb, -1, axis=0)
    lo, hi = segment_pair_intervals(va[ka], ea[ka], vb[kb], eb[kb], distance)
    return lo.reshape(M, Mb), hi.reshape(M, Mb)


def segment_pair_intervals(
    start_a: ArrayLike, end_a: ArrayLike, start_b: ArrayLike, end_b: ArrayLike,
    distance: float,
) -> tuple[FloatArray, FloatArray]:
    """Elementwise :func:`segment_capsule_intervals` for explicit segment pairs.

    Parameters
    ----------
    start_a, end_a, start_b, end_b : array_like, shape (P, 2)
        Pair ``i`` is segment ``start_a[i] → end_a[i]`` of A against segment
        ``start_b[i] → end_b[i]`` of B (metres).
    distance : float
        Capsule radius (m).

    Returns
    -------
    lo, hi : ndarray, shape (P,)
        Distances along the A segments; empty where ``hi <= lo``.
    """
    pa = np.asarray(start_a, dtype=np.float64)
    da = np.asarray(end_a, dtype=np.float64) - pa
    la = np.hypot(da[..., 0], da[..., 1])
    ea = da / np.where(la > 0, la, 1.0)[..., None]
    a = np.asarray(start_b, dtype=np.float64)
    b = np.asarray(end_b, dtype=np.float64)
    db = b - a
    m = np.hypot(db[..., 0], db[..., 1])
    f = db / np.where(m > 0, m, 1.0)[..., None]

    lo1, hi1 = _disk(pa, ea, a, distance)
    lo2, hi2 = _disk(pa, ea, b, distance)
    w = pa - a
    along0 = np.einsum("...i,...i->...", w, f)
    along1 = np.einsum("...i,...i->...", ea, f)
    across0 = w[..., 0] * f[..., 1] - w[..., 1] * f[..., 0]
    across1 = ea[..., 0] * f[..., 1] - ea[..., 1] * f[..., 0]
    s0, s1 = _slab(along0, along1, 0.0, m)
    c0, c1 = _slab(across0, across1, -distance, distance)
    lo3 = np.where(m <= 0, np.inf, np.maximum(s0, c0))
    hi3 = np.where(m <= 0, -np.inf, np.minimum(s1, c1))

    def _valid(lo_: FloatArray, hi_: FloatArray) -> tuple[FloatArray, FloatArray]:
        ok = hi_ > lo_
        return np.where(ok, lo_, np.inf), np.where(ok, hi_, -np.inf)

    lo1, hi1 = _valid(lo1, hi1)
    lo2, hi2 = _valid(lo2, hi2)
    lo3, hi3 = _valid(lo3, hi3)
    lo = np.clip(np.minimum(np.minimum(lo1, lo2), lo3), 0.0, la)
    hi = np.clip(np.maximum(np.maximum(hi1, hi2), hi3), 0.0, la)
    # Empty pieces clip to lo = la, hi = 0; zero-length A segments have none.
    hi = np.where(la <= 0, 0.0, hi)
    lo = np.where(la <= 0, 0.0, lo)
    return lo, hi
