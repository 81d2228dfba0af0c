"""The compiled coverage kernel (numba) against the numpy path: the same arcs, bit for bit."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import persimon.geometry._coverage as cov
from persimon.geometry import ClosedPath, disk_coverage

from . import test_coverage as hand

pytestmark = pytest.mark.skipif(importlib.util.find_spec("numba") is None,
                                reason="numba (persimon[fast]) not installed")


def _both(path: ClosedPath, rho: float, q: np.ndarray, mp: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    mp.setattr(cov, "COMPILED_MIN_POINTS", 0)
    a = disk_coverage(path, rho, q)
    mp.setattr(cov, "COMPILED_MIN_POINTS", 10**18)
    b = disk_coverage(path, rho, q)
    return a, b


def _same(a, b) -> None:  # type: ignore[no-untyped-def]
    assert a.length == b.length
    assert a.n_points == b.n_points
    np.testing.assert_array_equal(a.indptr, b.indptr)
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.end, b.end)


@pytest.mark.parametrize("case", [
    hand.test_square_hand_computed_arcs, hand.test_whole_loop_is_zero_to_length,
    hand.test_two_parallel_edges_give_two_arcs, hand.test_figure_eight_crossing_has_two_arcs,
    hand.test_tangency_is_dropped_and_near_tangency_is_exact,
    hand.test_long_segments_are_chunked_without_changing_arcs,
    hand.test_empty_inputs_and_errors, hand.test_many_points_share_one_tree_and_stay_exact,
])
def test_hand_derived_cases_hold_with_the_kernel(case, monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr(cov, "COMPILED_MIN_POINTS", 0)
    case()


def test_circle_formula_with_the_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cov, "COMPILED_MIN_POINTS", 0)
    for d, rho in [(8.0, 3.0), (10.5, 1.0), (2.0, 9.0)]:
        hand.test_circle_covered_length_matches_formula(d, rho)


coords = st.floats(0.0, 10.0, allow_nan=False, width=32)
polylines = st.lists(st.tuples(coords, coords), min_size=3, max_size=12).filter(
    lambda v: len({(round(x, 3), round(y, 3)) for x, y in v}) == len(v)
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(verts=polylines, rho=st.floats(0.05, 6.0), seed=st.integers(0, 2**32 - 1),
       smooth=st.booleans())
def test_kernel_equals_the_numpy_path(
    verts: list[tuple[float, float]], rho: float, seed: int, smooth: bool,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    path = ClosedPath.polyline(np.asarray(verts, dtype=np.float64))
    if smooth:  # many short segments, many chunks per disk: merging across vertices
        path = ClosedPath.circle([5.0, 5.0], 1.0 + rho, tolerance=1e-3)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-3, 13, size=(300, 2))
    # Points on vertices, on the path, at exactly rho from a vertex, and tangent to a segment.
    v = path.vertices
    k = min(20, v.shape[0])
    q[:k] = v[:k]
    q[k:2 * k] = path.point_at(rng.uniform(0, path.length, k))
    q[2 * k:3 * k] = v[:k] + rho * np.array([1.0, 0.0])
    d = np.roll(v, -1, axis=0)[:k] - v[:k]
    nrm = np.column_stack((-d[:, 1], d[:, 0])) / np.hypot(d[:, 0], d[:, 1])[:, None]
    q[3 * k:4 * k] = 0.5 * (v[:k] + np.roll(v, -1, axis=0)[:k]) + rho * nrm
    _same(*_both(path, rho, q, monkeypatch))


def test_kernel_equals_the_numpy_path_at_scale(monkeypatch: pytest.MonkeyPatch) -> None:
    # The benchmarks' layout (four overlapping circles of 122 segments, ρ = 0.8) at 30,000
    # points, above the default switch-over: identical arcs either way.
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    from bench_solve import RADIUS, make_instance

    import persimon.geometry._coverage_kernel as kernel

    paths, xy, _ = make_instance(30_000, 4)
    for k, p in enumerate(paths):
        # Robots 2 and 3 split the points between two threads.
        monkeypatch.setattr(kernel, "_THREAD_MIN_POINTS", 10**9 if k < 2 else 1_000)
        a, b = _both(p, RADIUS, xy, monkeypatch)
        _same(a, b)
        assert a.n_arcs > 5_000
