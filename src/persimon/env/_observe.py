"""Observations: the field under a footprint (fixed size, padded) and a coarse field map."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from persimon._arrays import unique

__all__ = ["PAD", "FieldMap", "Footprint"]

FloatArray = NDArray[np.float64]

#: Value of the unused slots of a footprint observation (the field itself is never < 0).
PAD = -1.0


class Footprint:
    """Which points lie under one robot's footprint at an arc position, as a fixed-size view.

    ``size`` is the largest number of points the footprint ever covers at once (at least 1),
    found by sweeping the coverage arcs; ``values(z, s)`` returns the field at the covered
    points in point order, then :data:`PAD` up to ``size``.
    """

    def __init__(self, arcs: object) -> None:
        L = float(arcs.length)  # type: ignore[attr-defined]
        indptr = np.asarray(arcs.indptr)  # type: ignore[attr-defined]
        self.length = L
        self.start = np.asarray(arcs.start, dtype=np.float64)  # type: ignore[attr-defined]
        self.end = np.asarray(arcs.end, dtype=np.float64)  # type: ignore[attr-defined]
        self.point = np.repeat(np.arange(indptr.size - 1), np.diff(indptr))
        # Sweep: +1 at every arc start, -1 at every end; arcs past L also cover [0, end - L].
        # Closed arcs: at a tie the start counts before the end, an upper bound on the count.
        lo = np.concatenate((self.start, np.zeros(int(np.sum(self.end > L)))))
        hi = np.concatenate((np.minimum(self.end, L), self.end[self.end > L] - L))
        pos = np.concatenate((lo, hi))
        step = np.concatenate((np.ones(lo.size), -np.ones(hi.size)))
        order = np.lexsort((-step, pos))
        self.size = max(1, int(np.cumsum(step[order]).max(initial=0)))

    def covered(self, s: float) -> NDArray[np.intp]:
        """Indices of the points under the footprint at in-lap arc length ``s`` (m), sorted."""
        L = self.length
        inside = ((self.start <= s) & (s <= self.end)) | (
            (self.start <= s + L) & (s + L <= self.end))
        return unique(self.point[inside])

    def values(self, z: FloatArray, s: float) -> FloatArray:
        """Field at the covered points then :data:`PAD`, shape (size,)."""
        out = np.full(self.size, PAD)
        idx = self.covered(s)[: self.size]
        out[: idx.size] = z[idx]
        return out


class FieldMap:
    """A coarse ``rows x cols`` map: the largest field among the points in each grid cell.

    The grid spans the points' bounding box; row 0 is the lowest ``y``, column 0 the lowest
    ``x``; a cell without points reads 0.
    """

    def __init__(self, xy: FloatArray, shape: tuple[int, int]) -> None:
        rows, cols = int(shape[0]), int(shape[1])
        self.shape = (rows, cols)
        lo = xy.min(axis=0)
        span = np.maximum(xy.max(axis=0) - lo, 1e-12)
        ix = np.clip(np.floor((xy[:, 0] - lo[0]) / span[0] * cols).astype(np.intp), 0, cols - 1)
        iy = np.clip(np.floor((xy[:, 1] - lo[1]) / span[1] * rows).astype(np.intp), 0, rows - 1)
        self.cell = iy * cols + ix

    def values(self, z: FloatArray) -> FloatArray:
        """The map, shape ``(rows, cols)``."""
        out = np.zeros(self.shape[0] * self.shape[1])
        np.maximum.at(out, self.cell, z)
        return out.reshape(self.shape)
