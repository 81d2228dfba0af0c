"""Array functions on closed polylines, the layer that `ClosedPath` delegates to.

A closed polyline is an ``(M, 2)`` float64 array of vertices; segment ``k`` joins vertex ``k``
to vertex ``(k + 1) % M`` (the closing vertex is not repeated). Arc length ``s`` starts at
vertex 0 and runs in the order of the vertices; every function taking ``s`` reduces it modulo
the length ``L`` first, so any real ``s`` (negative, or several laps ahead) is accepted.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "cumulative_length",
    "heading_at",
    "locate",
    "point_at",
    "segment_lengths",
    "segment_vectors",
    "tangent_at",
    "wrap",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def segment_vectors(vertices: ArrayLike) -> FloatArray:
    """Vector from each vertex to the next one, closing segment included.

    Parameters
    ----------
    vertices : array_like, shape (M, 2)
        Vertices of the closed polyline in metres.

    Returns
    -------
    ndarray, shape (M, 2)
        ``vertices[(k + 1) % M] - vertices[k]`` in metres.

    Examples
    --------
    >>> segment_vectors([[0, 0], [1, 0], [1, 1]]).tolist()
    [[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]]
    """
    v = np.asarray(vertices, dtype=np.float64)
    return np.roll(v, -1, axis=0) - v


def segment_lengths(vertices: ArrayLike) -> FloatArray:
    """Length of each segment of the closed polyline, shape (M,), metres.

    Examples
    --------
    >>> segment_lengths([[0, 0], [3, 0], [3, 4]]).tolist()
    [3.0, 4.0, 5.0]
    """
    d = segment_vectors(vertices)
    return np.hypot(d[:, 0], d[:, 1])


def cumulative_length(vertices: ArrayLike) -> FloatArray:
    """Arc length at each vertex and at the return to vertex 0, shape (M + 1,), metres.

    ``out[0] == 0`` and ``out[-1]`` is the total length ``L``.

    Examples
    --------
    >>> cumulative_length([[0, 0], [3, 0], [3, 4]]).tolist()
    [0.0, 3.0, 7.0, 12.0]
    """
    return np.concatenate(([0.0], np.cumsum(segment_lengths(vertices))))


def wrap(s: ArrayLike, length: float) -> FloatArray:
    """``s`` modulo ``length``, guaranteed to lie in ``[0, length)``.

    ``np.mod`` can return ``length`` itself for a tiny negative ``s`` (rounding); that value
    is mapped to 0 so callers can rely on the half-open range.

    Examples
    --------
    >>> wrap([-1.0, 0.0, 12.0, 25.0, -1e-300], 12.0).tolist()
    [11.0, 0.0, 0.0, 1.0, 0.0]
    """
    sw = np.mod(np.asarray(s, dtype=np.float64), length)
    return np.where(sw >= length, 0.0, sw)


def locate(cumulative: ArrayLike, s: ArrayLike) -> tuple[IntArray, FloatArray]:
    """Segment index and distance along that segment for arc length ``s``.

    Parameters
    ----------
    cumulative : array_like, shape (M + 1,)
        Cumulative arc length at the vertices (:func:`cumulative_length`), metres.
    s : array_like, any shape
        Arc length in metres, taken modulo ``L = cumulative[-1]``.

    Returns
    -------
    segment : ndarray of intp, same shape as ``s``
        Index ``k`` of the segment containing ``s``; at a vertex, the segment that starts
        there (so headings at a corner are those of the outgoing segment).
    offset : ndarray, same shape as ``s``
        ``s - cumulative[k]`` in metres, in ``[0, length of segment k)``.

    Examples
    --------
    >>> k, u = locate([0.0, 3.0, 7.0, 12.0], [0.0, 3.0, 5.0, 13.0])
    >>> k.tolist(), u.tolist()
    ([0, 1, 1, 0], [0.0, 0.0, 2.0, 1.0])
    """
    c = np.asarray(cumulative, dtype=np.float64)
    sw = wrap(s, float(c[-1]))
    # side="right": s exactly at a vertex belongs to the segment leaving it.  The clip guards
    # against zero-length trailing segments, which ClosedPath never has but callers might.
    k = np.clip(np.searchsorted(c, sw, side="right") - 1, 0, c.size - 2)
    return k.astype(np.intp), sw - c[k]


def point_at(vertices: ArrayLike, cumulative: ArrayLike, s: ArrayLike) -> FloatArray:
    """Point of the closed polyline at arc length ``s``.

    Parameters
    ----------
    vertices : array_like, shape (M, 2)
        Vertices in metres.
    cumulative : array_like, shape (M + 1,)
        Cumulative arc length (:func:`cumulative_length`), metres.
    s : array_like, any shape
        Arc length in metres (modulo ``L``).

    Returns
    -------
    ndarray, shape ``s.shape + (2,)``
        Positions in metres.

    Examples
    --------
    >>> v = [[0, 0], [3, 0], [3, 4]]
    >>> np.round(point_at(v, cumulative_length(v), [1.5, 5.0, -1.0]), 12).tolist()
    [[1.5, 0.0], [3.0, 2.0], [0.6, 0.8]]
    """
    v = np.asarray(vertices, dtype=np.float64)
    c = np.asarray(cumulative, dtype=np.float64)
    k, off = locate(c, s)
    d = segment_vectors(v)
    seg_len = np.diff(c)
    frac = off / seg_len[k]
    return v[k] + frac[..., None] * d[k]


def tangent_at(vertices: ArrayLike, cumulative: ArrayLike, s: ArrayLike) -> FloatArray:
    """Unit tangent (direction of travel) at arc length ``s``, shape ``s.shape + (2,)``.

    At a vertex the tangent of the outgoing segment is returned.

    Examples
    --------
    >>> v = [[0, 0], [3, 0], [3, 4]]
    >>> tangent_at(v, cumulative_length(v), [1.0, 3.0, 8.0]).tolist()
    [[1.0, 0.0], [0.0, 1.0], [-0.6, -0.8]]
    """
    v = np.asarray(vertices, dtype=np.float64)
    c = np.asarray(cumulative, dtype=np.float64)
    k, _ = locate(c, s)
    d = segment_vectors(v)
    return d[k] / np.diff(c)[k][..., None]


def heading_at(vertices: ArrayLike, cumulative: ArrayLike, s: ArrayLike) -> FloatArray:
    """Heading (angle of the tangent from the x axis) at arc length ``s``, radians in (-π, π].

    Examples
    --------
    >>> v = [[0, 0], [3, 0], [3, 4]]
    >>> np.round(heading_at(v, cumulative_length(v), [1.0, 3.0]), 6).tolist()
    [0.0, 1.570796]
    """
    t = tangent_at(vertices, cumulative, s)
    return np.arctan2(t[..., 1], t[..., 0])
