"""Small hand-built coverage cases shared by the sim tests."""

from __future__ import annotations

import numpy as np

from persimon.geometry import CoverageArcs


def arcs(length: float, per_point: list[list[tuple[float, float]]]) -> CoverageArcs:
    """CoverageArcs from a list (per point) of (start, end) arcs."""
    counts = [len(a) for a in per_point]
    flat = [x for a in per_point for x in a]
    start = np.array([a for a, _ in flat], dtype=float)
    end = np.array([b for _, b in flat], dtype=float)
    indptr = np.concatenate(([0], np.cumsum(counts))).astype(np.intp)
    return CoverageArcs(length, len(per_point), indptr, start, end)
