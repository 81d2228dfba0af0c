"""Exact overlap of path intervals with cells, vectorised (the linear maps of theory §3)."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._sparse import Csr

__all__ = [
    "ArcsLike",
    "arc_point_index",
    "gather_points",
    "interval_overlap",
    "interval_pieces",
    "point_overlap",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


class ArcsLike(Protocol):
    """What the controllers read from :class:`persimon.geometry.CoverageArcs`.

    Only the CSR-like arrays are used, so a hand-built object with the same attributes works
    (tests build small instances by hand).
    """

    @property
    def length(self) -> float: ...

    @property
    def n_points(self) -> int: ...

    @property
    def indptr(self) -> Any: ...

    @property
    def start(self) -> Any: ...

    @property
    def end(self) -> Any: ...


def arc_point_index(arcs: ArcsLike) -> IntArray:
    """Point index of every arc, shape (K,)."""
    indptr = np.asarray(arcs.indptr, dtype=np.intp)
    return np.repeat(np.arange(indptr.size - 1, dtype=np.intp), np.diff(indptr))


def _pieces(
    lo: FloatArray, hi: FloatArray, length: float
) -> tuple[FloatArray, FloatArray, IntArray]:
    """Split periodic intervals ``[lo, hi)`` into at most two pieces inside ``[0, L]``."""
    n = lo.size
    shift = np.floor(lo / length)
    a = lo - shift * length
    b = hi - shift * length
    # Floating noise can leave a == L after the shift; that piece is the start of the next lap.
    wrap0 = a >= length
    a = np.where(wrap0, a - length, a)
    b = np.where(wrap0, b - length, b)
    b = np.minimum(b, a + length)
    first_hi = np.minimum(b, length)
    second = b > length
    idx = np.arange(n, dtype=np.intp)
    x = np.concatenate((a, np.zeros(int(second.sum()))))
    y = np.concatenate((first_hi, b[second] - length))
    owner = np.concatenate((idx, idx[second]))
    return x, y, owner


def interval_pieces(
    lo: ArrayLike, hi: ArrayLike, breakpoints: ArrayLike, length: float
) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    """Cut periodic intervals ``[lo_k, hi_k)`` at the cell boundaries.

    Returns ``(owner, cell, x, y)``: piece ``i`` is ``[x_i, y_i) ⊂ S_{cell_i}`` (inside
    ``[0, L]``) and belongs to interval ``owner_i``. Zero-length pieces are dropped.
    """
    lo_a = np.asarray(lo, dtype=np.float64).ravel()
    hi_a = np.asarray(hi, dtype=np.float64).ravel()
    b = np.asarray(breakpoints, dtype=np.float64)
    J = b.size - 1
    x, y, owner = _pieces(lo_a, hi_a, float(length))
    keep = y > x
    x, y, owner = x[keep], y[keep], owner[keep]
    j0 = np.clip(np.searchsorted(b, x, side="right") - 1, 0, J - 1)
    j1 = np.clip(np.searchsorted(b, y, side="left") - 1, j0, J - 1)
    n_cells = j1 - j0 + 1
    total = int(n_cells.sum())
    offsets = np.arange(total, dtype=np.intp) - np.repeat(np.cumsum(n_cells) - n_cells, n_cells)
    cols = np.repeat(j0, n_cells) + offsets
    px = np.maximum(np.repeat(x, n_cells), b[cols])
    py = np.minimum(np.repeat(y, n_cells), b[cols + 1])
    ok = py > px
    return np.repeat(owner, n_cells)[ok], cols[ok], px[ok], py[ok]


def interval_overlap(
    lo: ArrayLike, hi: ArrayLike, breakpoints: ArrayLike, length: float
) -> Csr:
    """Overlap ``|[lo_k, hi_k) ∩ S_j|`` (metres) of periodic intervals with cells.

    Parameters
    ----------
    lo, hi : array_like, shape (K,)
        Interval ends in metres along a closed path of length ``L``; ``lo`` is any real,
        ``lo <= hi <= lo + L`` (an interval is taken modulo ``L`` and may wrap past ``s = L``).
    breakpoints : array_like, shape (J + 1,)
        Cell boundaries from 0 to ``L``.
    length : float
        Path length ``L`` in metres.

    Returns
    -------
    Csr, shape (K, J)
        Exact overlaps; row ``k`` sums to ``hi_k - lo_k``.

    Examples
    --------
    >>> m = interval_overlap([0.5, 3.5], [1.5, 4.5], [0.0, 1.0, 2.0, 4.0], 4.0)
    >>> m.toarray().tolist()
    [[0.5, 0.5, 0.0], [0.5, 0.0, 0.5]]
    """
    n = np.asarray(lo).size
    J = np.asarray(breakpoints).size - 1
    owner, cols, x, y = interval_pieces(lo, hi, breakpoints, length)
    return Csr.from_coo(owner, cols, y - x, (n, J))


def gather_points(arcs: ArcsLike, per_arc: Csr) -> Csr:
    """Per-point rows (N, J): the sum of the rows of ``per_arc`` (K, J) of each point's arcs.

    The product of the 0/1 matrix (N, K) of arcs by point with ``per_arc``, summed in arc
    order as scipy's sparse product sums it.
    """
    owner = arc_point_index(arcs)
    return Csr.from_coo(owner[per_arc.row_ids()], per_arc.indices, per_arc.data,
                        (int(arcs.n_points), per_arc.shape[1]))


def point_overlap(arcs: ArcsLike, breakpoints: ArrayLike) -> Csr:
    """``Φ_j(q) = |F(q) ∩ S_j|`` for every point, shape (N, J), from the arcs alone.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> arcs = SimpleNamespace(length=4.0, n_points=2, indptr=[0, 2, 2],
    ...                        start=[0.5, 3.5], end=[1.0, 4.5])
    >>> point_overlap(arcs, [0.0, 2.0, 4.0]).toarray().tolist()
    [[1.0, 0.5], [0.0, 0.0]]
    """
    # Pieces carry their arc's point index straight into the (N, J) matrix; duplicates (two
    # arcs of one point in one cell) are summed by the COO → CSR conversion.
    owner, cols, x, y = interval_pieces(arcs.start, arcs.end, breakpoints, float(arcs.length))
    J = np.asarray(breakpoints).size - 1
    return Csr.from_coo(arc_point_index(arcs)[owner], cols, y - x, (int(arcs.n_points), J))
