"""Compiled coverage arcs (numba): the arithmetic of :func:`disk_coverage`, point by point.

The numpy path of :mod:`persimon.geometry._coverage` finds candidate (point, chunk) pairs with
a ball query per chunk on a grid of the points, evaluates every pair's quadratic on flat
arrays, sorts the pieces by point and merges them. With numba (the ``fast`` extra) the same
steps run point by point instead, with no pair arrays at all:

1. *Grid.* A uniform grid over the chunks' balls; each cell lists, in chunk (= ``s``) order,
   the chunks whose ball's bounding box meets the cell. A point's candidates are its cell's
   list: a superset of the chunks whose ball holds it (extra candidates are rejected by the
   quadratic exactly as the numpy path's slack ones are).
2. *Quadratic.* Per candidate, the same floating-point operations in the same order as the
   numpy path (no fused multiply-add: numba does not contract without ``fastmath``), with
   the chunk constants computed by numpy, so every piece is the same bit for bit.
3. *Merge and wrap.* The pieces of a point come in ``s`` order, so they merge on the fly
   (a piece continues the arc when it starts where the last ended), and the first and last
   arcs join across ``s = 0`` as in step 5 of the numpy path.

Memory is the output (16 bytes per arc, 8 per point) plus the grid; the time is one pass over
each point's candidate chunks.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["grid_coverage"]

FloatArray = NDArray[np.float64]

#: Points from which the work is split between two threads.
_THREAD_MIN_POINTS = 200_000
#: Largest number of grid cells (a few MB of cell pointers whatever the path's extent).
_MAX_CELLS = 1 << 22


def _arcs_kernel(
    q: Any, x0: float, y0: float, g: float, nx: int, ny: int, cell_ptr: Any, cell_chunks: Any,
    P0: Any, dk: Any, lk: Any, base: Any, sc: Any, s0: Any, s1: Any, rho: float, snap: float,
    L: float,
) -> Any:  # pragma: no cover - compiled
    """``(indptr, start, end)`` of every point (see the module notes)."""
    N = q.shape[0]
    cap = max(16, N)
    starts = np.empty(cap)
    ends = np.empty(cap)
    indptr = np.zeros(N + 1, dtype=np.int64)
    K = 0
    for i in range(N):
        qx = q[i, 0]
        qy = q[i, 1]
        cx = int(np.floor((qx - x0) / g))
        cy = int(np.floor((qy - y0) / g))
        first = K
        if 0 <= cx < nx and 0 <= cy < ny:
            c = cy * nx + cx
            have = False
            cur_a = 0.0
            cur_b = 0.0
            for u in range(cell_ptr[c], cell_ptr[c + 1]):
                k = cell_chunks[u]
                w0 = qx - P0[k, 0]
                w1 = qy - P0[k, 1]
                d0 = dk[k, 0]
                d1 = dk[k, 1]
                along = (w0 * d0 + w1 * d1) / lk[k]
                h = np.abs(w0 * d1 - w1 * d0) / lk[k]
                if not h < rho - snap:
                    continue
                half = np.sqrt((rho - h) * (rho + h))
                a = base[k] + (along - half) * sc[k]
                if a < s0[k]:
                    a = s0[k]
                b = base[k] + (along + half) * sc[k]
                if b > s1[k]:
                    b = s1[k]
                if a - s0[k] <= snap:
                    a = s0[k]
                if s1[k] - b <= snap:
                    b = s1[k]
                if not b - a > snap:
                    continue
                if have and not a > cur_b:
                    cur_b = b  # touches the current arc: one arc
                    continue
                if have:
                    if cap == K:
                        starts, ends, cap = _grow(starts, ends, cap)
                    starts[K] = cur_a
                    ends[K] = cur_b
                    K += 1
                have = True
                cur_a = a
                cur_b = b
            if have:
                if cap == K:
                    starts, ends, cap = _grow(starts, ends, cap)
                starts[K] = cur_a
                ends[K] = cur_b
                K += 1
        # Wrap-around: the first arc from 0 and the last to L are one arc across s = 0.
        if K - first >= 2 and starts[first] == 0.0 and ends[K - 1] == L:
            ends[K - 1] = ends[first] + L
            for m in range(first, K - 1):
                starts[m] = starts[m + 1]
                ends[m] = ends[m + 1]
            K -= 1
        indptr[i + 1] = K
    return indptr, starts[:K].copy(), ends[:K].copy()


def _grow(starts: Any, ends: Any, cap: int) -> Any:  # pragma: no cover - compiled
    cap2 = 2 * cap
    s2 = np.empty(cap2)
    e2 = np.empty(cap2)
    s2[:cap] = starts
    e2[:cap] = ends
    return s2, e2, cap2


def _cell_lists(
    lo_x: Any, hi_x: Any, lo_y: Any, hi_y: Any, nx: int, ny: int
) -> Any:  # pragma: no cover - compiled
    """CSR of the chunks (ascending) meeting each cell, from each chunk's cell range."""
    M = lo_x.size
    counts = np.zeros(nx * ny + 1, dtype=np.int64)
    for k in range(M):
        for cy in range(lo_y[k], hi_y[k] + 1):
            for cx in range(lo_x[k], hi_x[k] + 1):
                counts[cy * nx + cx + 1] += 1
    for c in range(nx * ny):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    out = np.empty(counts[-1], dtype=np.int64)
    for k in range(M):  # chunks in order, so every cell's list is ascending
        for cy in range(lo_y[k], hi_y[k] + 1):
            for cx in range(lo_x[k], hi_x[k] + 1):
                c = cy * nx + cx
                out[fill[c]] = k
                fill[c] += 1
    return counts, out


@lru_cache(maxsize=1)
def _kernels() -> tuple[Any, Any]:
    import numba  # optional and heavy: imported on first use

    global _grow  # the arcs kernel calls it compiled
    _grow = numba.njit(cache=True, nogil=True)(_grow)
    return (numba.njit(cache=True, nogil=True)(_arcs_kernel),
            numba.njit(cache=True, nogil=True)(_cell_lists))


def grid_coverage(
    q: FloatArray, P0: FloatArray, dk: FloatArray, lk: FloatArray, base: FloatArray,
    sc: FloatArray, s0: FloatArray, s1: FloatArray, centre: FloatArray, ball: FloatArray,
    rho: float, snap: float, L: float,
) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
    """Arcs of every point from the chunk constants of :func:`disk_coverage` (per chunk
    ``k``: start vertex ``P0``, direction ``dk``, true length ``lk``, stored arc length
    ``base`` at ``P0``, scale ``sc``, range ``[s0, s1]``, ball ``centre``/``ball``)."""
    arcs, cells = _kernels()
    lo = centre - ball[:, None]
    hi = centre + ball[:, None]
    x0, y0 = float(lo[:, 0].min()), float(lo[:, 1].min())
    span = max(float(hi[:, 0].max()) - x0, float(hi[:, 1].max()) - y0)
    # Cells of about a ball radius hold few chunks each; coarser only for huge extents.
    g = max(0.5 * float(ball.min()), span / np.sqrt(_MAX_CELLS), 1e-300)
    nx = int(np.floor((float(hi[:, 0].max()) - x0) / g)) + 1
    ny = int(np.floor((float(hi[:, 1].max()) - y0) / g)) + 1
    cl = np.floor((lo - [x0, y0]) / g).astype(np.int64)
    ch = np.minimum(np.floor((hi - [x0, y0]) / g).astype(np.int64), [nx - 1, ny - 1])
    cell_ptr, cell_chunks = cells(cl[:, 0].copy(), ch[:, 0].copy(), cl[:, 1].copy(),
                                  ch[:, 1].copy(), nx, ny)
    rest = (x0, y0, g, nx, ny, cell_ptr, cell_chunks, np.ascontiguousarray(P0),
            np.ascontiguousarray(dk), lk, base, sc, s0, s1, float(rho), float(snap), float(L))
    q = np.ascontiguousarray(q)
    N = q.shape[0]
    n_threads = 1 if N < _THREAD_MIN_POINTS else min(2, os.cpu_count() or 1)
    if n_threads == 1:
        return arcs(q, *rest)  # type: ignore[no-any-return]
    # The kernel releases the GIL: threads on consecutive point ranges, joined in order.
    cuts = np.linspace(0, N, n_threads + 1).astype(np.intp)
    with ThreadPoolExecutor(n_threads) as pool:
        parts = list(pool.map(lambda k: arcs(q[cuts[k]:cuts[k + 1]], *rest), range(n_threads)))
    shift = np.cumsum([0] + [int(part[0][-1]) for part in parts[:-1]])
    indptr = np.concatenate([parts[0][0][:1]] + [part[0][1:] + o for part, o in
                                                 zip(parts, shift, strict=True)])
    return (indptr, np.concatenate([part[1] for part in parts]),
            np.concatenate([part[2] for part in parts]))
