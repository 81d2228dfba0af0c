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
from ._arcs_cases import case_path, hard_points, polylines, same_arcs

pytestmark = pytest.mark.skipif(importlib.util.find_spec("numba") is None,
                                reason="numba (persimon[fast]) not installed")


def _both(path: ClosedPath, rho: float, q: np.ndarray, mp: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    mp.setattr(cov, "COMPILED_MIN_POINTS", 0)
    a = disk_coverage(path, rho, q)
    mp.setattr(cov, "COMPILED_MIN_POINTS", 10**18)
    b = disk_coverage(path, rho, q)
    return a, b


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


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(verts=polylines, rho=st.floats(0.05, 6.0), seed=st.integers(0, 2**32 - 1),
       smooth=st.booleans())
def test_kernel_equals_the_numpy_path(
    verts: list[tuple[float, float]], rho: float, seed: int, smooth: bool,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    path = case_path(verts, rho, smooth)
    q = hard_points(path, rho, seed)
    same_arcs(*_both(path, rho, q, monkeypatch))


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
        same_arcs(a, b)
        assert a.n_arcs > 5_000
