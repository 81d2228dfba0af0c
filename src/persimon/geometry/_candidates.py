"""Points in balls: every ``(point, ball)`` pair with ``|q - c| ≤ r``, from a grid of the points.

Step 2 of :func:`persimon.geometry.disk_coverage`'s numpy path. What it needs is a superset of
the pairs whose point lies within the footprint of the ball's chunk (extra pairs are rejected
by the quadratic), grouped by ball in ball order. A uniform grid of square cells of side
``g ≥ max r`` answers it with sorts and binary searches only (no scipy.spatial, whose import
costs more than the whole coverage of 10,000 points):

* cell ``(i, j) = (⌊(x - x₀)/g⌋, ⌊(y - y₀)/g⌋)`` of each point; the points are sorted by
  ``(i, rank of j)``, so the points of one column ``i`` with ``j`` in a range are one
  contiguous run, found by two binary searches (ranks keep the keys below ``N²`` whatever
  the extent, so nothing overflows);
* a ball of radius ``r ≤ g`` meets at most 3 columns and 3 rows of cells: per ball, at most
  3 runs, concatenated in ball order, then filtered by distance.

The distance filter keeps a point when ``|q - c|² ≤ (r (1 + 1e-9))²`` and the cells searched
cover a slightly larger square still (by a relative ``1e-9`` and 16 ulp of the largest
coordinate), so no point the filter keeps is lost to the rounding of its cell. The balls of
:func:`~persimon.geometry.disk_coverage` already carry a ``1e-9`` relative slack over the
footprint, so a point kept or dropped by rounding at a ball's edge lies farther from the chunk
than the footprint and has no piece either way.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
from numpy.typing import NDArray

from persimon._arrays import unique

__all__ = ["ball_candidates"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Candidate pairs examined per batch of balls (memory: about 50 bytes per pair).
_BATCH_PAIRS = 1 << 22


class _PointGrid:
    """The points sorted by grid cell (column, then rank of the row) for cell side ``g``."""

    def __init__(self, q: FloatArray, g: float) -> None:
        self.g = g
        self.x0, self.y0 = float(q[:, 0].min()), float(q[:, 1].min())
        col = np.floor((q[:, 0] - self.x0) / g).astype(np.int64)
        row = np.floor((q[:, 1] - self.y0) / g).astype(np.int64)
        self.cols = unique(col)
        self.rows = unique(row)
        self.n_rows = self.rows.size
        key = np.searchsorted(self.cols, col) * self.n_rows + np.searchsorted(self.rows, row)
        self.order = np.argsort(key, kind="stable").astype(np.intp)
        self.keys = key[self.order]
        # Coordinates in grid order: a run is a contiguous range of these.
        self.xs = np.ascontiguousarray(q[self.order, 0])
        self.ys = np.ascontiguousarray(q[self.order, 1])

    def runs(self, centre: FloatArray, radius: FloatArray) -> tuple[IntArray, IntArray, IntArray]:
        """Per ball and column met: ``(ball, first, stop)`` into :attr:`order`, in ball order.

        ``radius`` ≤ ``g / (1 + 1e-6)``: a ball's square spans at most 3 columns.
        """
        g = self.g
        c_lo = np.floor((centre[:, 0] - radius - self.x0) / g).astype(np.int64)
        r_lo = np.floor((centre[:, 1] - radius - self.y0) / g).astype(np.int64)
        r_hi = np.floor((centre[:, 1] + radius - self.y0) / g).astype(np.int64)
        # Row ranks [lo, hi) of the rows within [r_lo, r_hi] that hold points.
        rank_lo = np.searchsorted(self.rows, r_lo, side="left")
        rank_hi = np.searchsorted(self.rows, r_hi, side="right")
        n = centre.shape[0]
        # radius <= g: a ball spans at most 3 columns, c_lo .. c_lo + 2.
        ball = np.repeat(np.arange(n, dtype=np.intp), 3)
        col = (c_lo[:, None] + np.arange(3)).reshape(-1)
        c_hi = np.floor((centre[:, 0] + radius - self.x0) / g).astype(np.int64)
        rank = np.searchsorted(self.cols, col)
        ok = (col <= np.repeat(c_hi, 3)) & (rank < self.cols.size)
        ok[ok] = self.cols[rank[ok]] == col[ok]
        ball, rank = ball[ok], rank[ok]
        first = np.searchsorted(self.keys, rank * self.n_rows + rank_lo[ball], side="left")
        stop = np.searchsorted(self.keys, rank * self.n_rows + rank_hi[ball], side="left")
        keep = stop > first
        return ball[keep], first[keep].astype(np.intp), stop[keep].astype(np.intp)


_GRID_CACHE: list[tuple[bytes, _PointGrid]] = []


def _grid(q: FloatArray, g: float) -> _PointGrid:
    """The grid of the points, cached by content and cell side (one entry).

    Every robot of a scenario covers the same points, usually with the same footprint (so
    the same power-of-two cell side): hashing the coordinates is much cheaper than sorting
    them again, and a content key cannot go stale the way an identity key could.
    """
    qc = np.ascontiguousarray(q)
    key = hashlib.blake2b(qc.view(np.uint8).data, digest_size=16).digest()
    key += repr((qc.shape, g)).encode()
    for k, grid in _GRID_CACHE:
        if k == key:
            return grid
    grid = _PointGrid(qc, g)
    _GRID_CACHE[:] = [(key, grid)]
    return grid


def ball_candidates(q: FloatArray, centre: FloatArray, radius: FloatArray) -> tuple[IntArray,
                                                                                     IntArray]:
    """``(point, ball)`` index pairs with ``|q[point] - centre[ball]| ≤ radius[ball]``.

    Pairs come grouped by ball in increasing ball order (a point at most once per ball);
    within a ball their order is unspecified. See the module notes for the rounding slack.

    Parameters
    ----------
    q : ndarray, shape (N, 2)
        Points (finite), N ≥ 1.
    centre : ndarray, shape (M, 2)
        Ball centres.
    radius : ndarray, shape (M,)
        Ball radii, > 0.

    Examples
    --------
    >>> q = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]])
    >>> pt, ball = ball_candidates(q, np.array([[0.0, 0.0], [5.0, 4.0]]), np.array([1.0, 1.0]))
    >>> sorted(zip(ball.tolist(), pt.tolist()))
    [(0, 0), (0, 1), (1, 2)]
    """
    r_keep = radius * (1.0 + 1e-9)
    # The squares searched are larger than the kept disks by more than the rounding of a
    # cell index (a few ulp of the largest coordinate), so no kept point is in a cell the
    # search misses, even for a millimetre footprint a billion metres from the origin.
    extent = float(np.max(np.abs(q))) + float(np.max(np.abs(centre)))
    r_box = r_keep * (1.0 + 1e-9) + 16 * np.finfo(np.float64).eps * extent
    # A power of two above the largest box radius (by more than rounding, so that a box spans
    # at most 3 cells a side): the same side, and the cached grid, for every robot with the
    # same footprint and similar chunks.
    g = 2.0 ** math.ceil(math.log2(float(r_box.max()) * (1.0 + 1e-6)))
    grid = _grid(q, g)
    ball, first, stop = grid.runs(centre, r_box)
    length = stop - first
    pts: list[IntArray] = []
    balls: list[IntArray] = []
    ends = np.cumsum(length)
    cx, cy = np.ascontiguousarray(centre[:, 0]), np.ascontiguousarray(centre[:, 1])
    at = 0
    while at < ball.size:
        # Runs of whole balls whose pairs fit the batch (at least one run).
        upto = int(np.searchsorted(ends, (ends[at - 1] if at else 0) + _BATCH_PAIRS, "right"))
        upto = max(upto, at + 1)
        b, f, n = ball[at:upto], first[at:upto], length[at:upto]
        total = int(n.sum())
        pos = np.repeat(f - (np.cumsum(n) - n), n) + np.arange(total, dtype=np.intp)
        dx = grid.xs[pos] - np.repeat(cx[b], n)
        dy = grid.ys[pos] - np.repeat(cy[b], n)
        near = np.flatnonzero(dx * dx + dy * dy <= np.repeat(r_keep[b] * r_keep[b], n))
        pts.append(grid.order[pos[near]])
        balls.append(np.repeat(b, n)[near])
        at = upto
    if not pts:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty.copy()
    return np.concatenate(pts), np.concatenate(balls)
