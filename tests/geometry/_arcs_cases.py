"""What the coverage back-end tests share: random polylines, hard query points, arc equality.

Two pairs of back ends are compared arc for arc (the compiled kernel against the numpy path,
``test_coverage_kernel.py``; the grid candidates against the KD-tree they replaced,
``test_candidates.py``) on the same kind of cases.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from persimon.geometry import ClosedPath, CoverageArcs

coords = st.floats(0.0, 10.0, allow_nan=False, width=32)
#: Closed polylines of 3–12 distinct vertices in a 10 m square.
polylines = st.lists(st.tuples(coords, coords), min_size=3, max_size=12).filter(
    lambda v: len({(round(x, 3), round(y, 3)) for x, y in v}) == len(v)
)


def case_path(verts: list[tuple[float, float]], rho: float, smooth: bool) -> ClosedPath:
    """The polyline ``verts``, or (``smooth``) a finely chorded circle: many short segments,
    many chunks per disk, merging across vertices."""
    if smooth:
        return ClosedPath.circle([5.0, 5.0], 1.0 + rho, tolerance=1e-3)
    return ClosedPath.polyline(np.asarray(verts, dtype=np.float64))


def hard_points(path: ClosedPath, rho: float, seed: int, n: int = 300) -> np.ndarray:
    """``n`` random points around ``path``, the first ones on its vertices, on the path, at
    exactly ``rho`` from a vertex and tangent to a segment (the footprint's edge cases)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-3, 13, size=(n, 2))
    v = path.vertices
    k = min(20, v.shape[0])
    q[:k] = v[:k]
    q[k:2 * k] = path.point_at(rng.uniform(0, path.length, k))
    q[2 * k:3 * k] = v[:k] + rho * np.array([1.0, 0.0])
    d = np.roll(v, -1, axis=0)[:k] - v[:k]
    nrm = np.column_stack((-d[:, 1], d[:, 0])) / np.hypot(d[:, 0], d[:, 1])[:, None]
    q[3 * k:4 * k] = 0.5 * (v[:k] + np.roll(v, -1, axis=0)[:k]) + rho * nrm
    return q


def same_arcs(a: CoverageArcs, b: CoverageArcs) -> None:
    """The same arcs bit for bit (equal floats, not close ones)."""
    assert a.length == b.length
    assert a.n_points == b.n_points
    np.testing.assert_array_equal(a.indptr, b.indptr)
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.end, b.end)
