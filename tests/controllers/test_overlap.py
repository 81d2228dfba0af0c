"""Interval-to-cell overlaps against a direct brute-force sum over periodic copies."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from persimon.controllers._overlap import interval_overlap, point_overlap

from ._helpers import arcs


def _brute(lo: float, hi: float, b: np.ndarray, L: float) -> np.ndarray:
    # Overlap of [lo, hi) with every periodic copy [b_j + kL, b_{j+1} + kL).
    out = np.zeros(b.size - 1)
    for k in range(-3, 4):
        lo_c = np.maximum(lo, b[:-1] + k * L)
        hi_c = np.minimum(hi, b[1:] + k * L)
        out += np.maximum(hi_c - lo_c, 0.0)
    return out


@settings(max_examples=60, deadline=None)
@given(
    lo=st.floats(-20, 20),
    frac=st.floats(0, 1),
    cuts=st.lists(st.floats(0.01, 0.99), min_size=0, max_size=6, unique=True),
)
def test_interval_overlap_matches_brute_force(lo: float, frac: float, cuts: list[float]) -> None:
    L = 7.0
    b = np.concatenate(([0.0], np.sort(cuts) * L, [L]))
    hi = lo + frac * L
    got = interval_overlap([lo], [hi], b, L).toarray()[0]
    np.testing.assert_allclose(got, _brute(lo, hi, b, L), atol=1e-9)
    assert abs(got.sum() - (hi - lo)) < 1e-9


def test_point_overlap_matches_geometry_cell_overlap() -> None:
    # A second, independent implementation lives in persimon.geometry.
    a = arcs(10.0, [[(1.0, 2.5), (6.0, 10.5)], [], [(0.0, 10.0)], [(9.5, 12.0)]])
    b = np.array([0.0, 0.7, 2.0, 5.0, 9.9, 10.0])
    np.testing.assert_allclose(
        point_overlap(a, b).toarray(), a.cell_overlap(b).toarray(), atol=1e-12
    )
