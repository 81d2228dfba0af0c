"""Grid ball queries (geometry/_candidates.py) against brute force and the KD-tree they replace.

Two oracles: every (point, ball) distance computed directly, and disk_coverage with the
candidates of scipy's cKDTree (the numpy path before the grid), which must give the same arcs
bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import persimon.geometry._coverage as cov
from persimon.geometry import ClosedPath, CoverageArcs, disk_coverage
from persimon.geometry._candidates import _GRID_CACHE, ball_candidates

from ._arcs_cases import case_path, hard_points, polylines, same_arcs


def _check_against_brute_force(q: np.ndarray, c: np.ndarray, r: np.ndarray) -> None:
    _GRID_CACHE.clear()
    pt, ball = ball_candidates(q, c, r)
    assert np.all(np.diff(ball) >= 0)  # grouped by ball, in ball order
    pairs = set(zip(ball.tolist(), pt.tolist(), strict=True))
    assert len(pairs) == pt.size  # a point at most once per ball
    d = np.hypot(q[None, :, 0] - c[:, None, 0], q[None, :, 1] - c[:, None, 1])
    want = {(int(b), int(p)) for b, p in zip(*np.nonzero(d <= r[:, None]), strict=True)}
    assert want <= pairs  # nothing within a ball is missed
    # and nothing returned is farther than the documented slack (1e-9 relative, + rounding)
    assert np.all(d[ball, pt] <= r[ball] * (1 + 2e-9))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 400),
    m=st.integers(1, 40),
    scale=st.sampled_from([1e-3, 1.0, 1e3, 1e8]),
    radius=st.floats(1e-3, 3.0),
    clustered=st.booleans(),
)
def test_grid_queries_find_every_point_of_every_ball(
    seed: int, n: int, m: int, scale: float, radius: float, clustered: bool
) -> None:
    rng = np.random.default_rng(seed)
    offset = rng.uniform(-1e6, 1e6, 2) if scale > 1 else np.zeros(2)
    q = offset + scale * rng.uniform(-1, 1, size=(n, 2))
    if clustered:  # many points in few cells, and repeated points
        q[: n // 2] = q[0] + scale * 1e-3 * rng.normal(size=(n // 2, 2))
        q[-1] = q[0]
    c = q[rng.integers(0, n, m)] + scale * radius * rng.uniform(-1, 1, size=(m, 2))
    r = scale * radius * rng.uniform(0.5, 1.0, m)
    _check_against_brute_force(q, c, r)


def test_points_on_cell_boundaries_and_at_exactly_the_radius() -> None:
    # Cell side is the power of two above the radius (here 1.0 for r = 0.75): points on the
    # integer grid lines, and points exactly 0.75 (a binary fraction, so |q - c| = r exactly)
    # from a centre on a grid line, are found.
    g = np.arange(-3.0, 4.0)
    q = np.array([(x, y) for x in g for y in g] + [(0.75, 0.0), (0.0, -0.75), (2.0, 2.75)])
    c = np.array([[0.0, 0.0], [2.0, 2.0], [-1.0, 3.0], [0.5, 0.5]])
    r = np.full(4, 0.75)
    _check_against_brute_force(q, c, r)
    pt, ball = ball_candidates(q, c, r)
    got = {tuple(q[p]) for p, b in zip(pt.tolist(), ball.tolist(), strict=True) if b == 0}
    assert {(0.0, 0.0), (0.75, 0.0), (0.0, -0.75)} <= got


def test_no_candidates_and_batches(monkeypatch: pytest.MonkeyPatch) -> None:
    q = np.array([[0.0, 0.0], [10.0, 10.0]])
    pt, ball = ball_candidates(q, np.array([[5.0, 5.0]]), np.array([1.0]))
    assert pt.size == ball.size == 0
    # Tiny batches: runs of one ball split between batches keep the ball order.
    import persimon.geometry._candidates as cand

    monkeypatch.setattr(cand, "_BATCH_PAIRS", 3)
    rng = np.random.default_rng(0)
    q = rng.uniform(0, 10, size=(500, 2))
    c = rng.uniform(0, 10, size=(30, 2))
    _check_against_brute_force(q, c, np.full(30, 1.5))


# ---------------------------------------------------------------- the KD-tree it replaced


def _kdtree_candidates(q: np.ndarray, centre: np.ndarray, ball: np.ndarray) -> tuple[np.ndarray,
                                                                                    np.ndarray]:
    # The numpy path's step 2 before the grid, as it was.
    from scipy.spatial import cKDTree

    hits = cKDTree(q).query_ball_point(centre, ball, return_sorted=False)
    nhit = np.fromiter((len(h) for h in hits), dtype=np.intp, count=len(hits))
    if nhit.sum() == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    pt = np.concatenate([h for h in hits if h]).astype(np.intp, copy=False)
    return pt, np.repeat(np.arange(len(hits), dtype=np.intp), nhit)


def _both(path: ClosedPath, rho: float, q: np.ndarray,
          mp: pytest.MonkeyPatch) -> tuple[CoverageArcs, CoverageArcs]:
    mp.setattr(cov, "COMPILED_MIN_POINTS", 10**18)
    _GRID_CACHE.clear()
    grid = disk_coverage(path, rho, q)
    with mp.context() as m:
        m.setattr(cov, "ball_candidates", _kdtree_candidates)
        tree = disk_coverage(path, rho, q)
    return grid, tree


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(verts=polylines, rho=st.floats(0.05, 6.0), seed=st.integers(0, 2**32 - 1),
       smooth=st.booleans())
def test_grid_and_kdtree_candidates_give_the_same_arcs(
    verts: list[tuple[float, float]], rho: float, seed: int, smooth: bool,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    path = case_path(verts, rho, smooth)
    q = hard_points(path, rho, seed)
    same_arcs(*_both(path, rho, q, monkeypatch))


def test_grid_and_kdtree_agree_on_the_benchmark_layout(monkeypatch: pytest.MonkeyPatch) -> None:
    # bench_cli_e2e's instance (four overlapping circles, ρ = 0.8) at 10,000 points.
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    from bench_solve import RADIUS, make_instance

    paths, xy, _ = make_instance(10_000, 4)
    for p in paths:
        a, b = _both(p, RADIUS, xy, monkeypatch)
        same_arcs(a, b)
        assert a.n_arcs > 1_000


def test_far_away_long_segments_and_a_tiny_footprint(monkeypatch: pytest.MonkeyPatch) -> None:
    # Coordinates near 1e6 m, a 100 m segment chunked for a 5 cm footprint, points around it.
    base = np.array([1e6, -1e6])
    path = ClosedPath.polyline(base + np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 3.0],
                                                [0.0, 3.0]]))
    rng = np.random.default_rng(1)
    q = base + np.column_stack((rng.uniform(-1, 101, 3000), rng.uniform(-0.2, 3.2, 3000)))
    a, b = _both(path, 0.05, q, monkeypatch)
    same_arcs(a, b)
    assert a.n_arcs > 100


def test_a_millimetre_footprint_a_billion_metres_out(monkeypatch: pytest.MonkeyPatch) -> None:
    # Cell indices of coordinates near 1e9 m are rounded to ~1e-7 m, a tenth of the footprint;
    # one point at the opposite corner makes the grid span the whole coordinate range.
    rng = np.random.default_rng(5)
    for _ in range(5):
        base = rng.uniform(-1e9 + 10, 1e9 - 10, 2)
        path = ClosedPath.polyline(base + rng.uniform(0.01, 2) * np.array(
            [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]))
        rho = 1e-3
        q = path.point_at(rng.uniform(0, path.length, 2000))
        q = np.vstack([q + rng.uniform(-2 * rho, 2 * rho, q.shape), [[-1e9 + 1, -1e9 + 1]]])
        a, b = _both(path, rho, q, monkeypatch)
        same_arcs(a, b)
        assert a.n_arcs > 500
