"""Exact coverage arcs: hand-derived cases, a brute-force oracle, and invariants (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from persimon.errors import InputError
from persimon.geometry import ClosedPath, CoverageArcs, aligned_breakpoints, disk_coverage
from persimon.geometry._coverage import _stable_order
from persimon.motion import SpeedProfile

SQUARE = ClosedPath.polyline([[0, 0], [4, 0], [4, 4], [0, 4]])  # L = 16, s = 0 at (0, 0)
R75 = math.sqrt(0.75)  # half-chord of a unit disk at distance 0.5 from a line


def _arcs(arcs: CoverageArcs, i: int) -> list[list[float]]:
    return arcs.arcs_of(i).tolist()


def _check_layout(arcs: CoverageArcs) -> None:
    """The CSR contract of docs/architecture.md."""
    L = arcs.length
    assert arcs.indptr[0] == 0
    assert arcs.indptr[-1] == arcs.n_arcs
    assert np.all(np.diff(arcs.indptr) >= 0)
    assert np.all(arcs.start >= 0)
    assert np.all(arcs.start < L)
    assert np.all(arcs.end > arcs.start)
    assert np.all(arcs.end <= arcs.start + L)
    for i in range(arcs.n_points):
        a = arcs.arcs_of(i)
        if a.shape[0] > 1:
            # Sorted, disjoint, not touching, and the last one (possibly wrapping) does not
            # reach round to the first.
            assert np.all(a[1:, 0] > a[:-1, 1])
            assert a[-1, 1] < a[0, 0] + L


# ---------------------------------------------------------------- hand-derived cases
def test_square_hand_computed_arcs() -> None:
    q = [
        [2.0, -0.5],  # below the bottom edge (s 0..4): foot s = 2, h = 0.5
        [4.5, 2.0],  # right of the right edge (s 4..8): foot s = 6
        [4.0, 0.0],  # on vertex 1 (s = 4): [3, 4] + [4, 5] touch there → one arc
        [3.5, 0.5],  # inside near vertex 1: [3.5 - R75, 4] + [4, 4.5 + R75]
        [2.0, 2.0],  # centre, 2 m from every edge: never covered
        [0.0, 0.0],  # vertex 0: [15, 16] + [0, 1] → one wrap-around arc [15, 17]
        [0.5, 0.5],  # near vertex 0: [15.5 - R75, 16] + [0, 0.5 + R75]
    ]
    arcs = disk_coverage(SQUARE, 1.0, q)
    _check_layout(arcs)
    np.testing.assert_allclose(_arcs(arcs, 0), [[2 - R75, 2 + R75]])
    np.testing.assert_allclose(_arcs(arcs, 1), [[6 - R75, 6 + R75]])
    assert _arcs(arcs, 2) == [[3.0, 5.0]]
    np.testing.assert_allclose(_arcs(arcs, 3), [[3.5 - R75, 4.5 + R75]])
    assert _arcs(arcs, 4) == []
    assert _arcs(arcs, 5) == [[15.0, 17.0]]
    np.testing.assert_allclose(_arcs(arcs, 6), [[15.5 - R75, 16.5 + R75]])
    assert arcs.counts().tolist() == [1, 1, 1, 1, 0, 1, 1]


def test_whole_loop_is_zero_to_length() -> None:
    # Unit square, centre (0.5, 0.5): the farthest path points (corners) are √0.5 < 1 away.
    p = ClosedPath.polyline([[0, 0], [1, 0], [1, 1], [0, 1]])
    arcs = disk_coverage(p, 1.0, [[0.5, 0.5]])
    assert _arcs(arcs, 0) == [[0.0, 4.0]]
    # ... also when s = 0 is not at a corner.
    shifted = disk_coverage(p.shifted(0.3), 1.0, [[0.5, 0.5]])
    assert _arcs(shifted, 0) == [[0.0, shifted.length]]


def test_two_parallel_edges_give_two_arcs() -> None:
    # 10 × 1 rectangle, ρ = 0.6, point in the middle: 0.5 m from both long edges, each covered
    # over 2 sqrt(0.6² - 0.5²); bottom edge foot at s = 5, top edge (s 11..21) at s = 16.
    p = ClosedPath.polyline([[0, 0], [10, 0], [10, 1], [0, 1]])
    arcs = disk_coverage(p, 0.6, [[5.0, 0.5]])
    half = math.sqrt(0.6**2 - 0.5**2)
    np.testing.assert_allclose(_arcs(arcs, 0), [[5 - half, 5 + half], [16 - half, 16 + half]])


def test_figure_eight_crossing_has_two_arcs() -> None:
    # Bow tie (0,0) → (2,2) → (2,0) → (0,2): the diagonals cross at (1,1), at s = √2 on the
    # first and s = √2 + 2 + √2 + √2 = 2 + 3√2 on the third segment; the vertical edges are
    # 1 m away. With ρ = 0.5 each pass covers exactly [c - 0.5, c + 0.5].
    p = ClosedPath.polyline([[0, 0], [2, 2], [2, 0], [0, 2]])
    arcs = disk_coverage(p, 0.5, [[1.0, 1.0]])
    c1, c2 = math.sqrt(2), 2 + 3 * math.sqrt(2)
    np.testing.assert_allclose(_arcs(arcs, 0), [[c1 - 0.5, c1 + 0.5], [c2 - 0.5, c2 + 0.5]])
    assert arcs.covered_length()[0] == pytest.approx(2.0)


TRI = ClosedPath.polyline([[0, 0], [10, 0], [5, 8]])


def test_tangency_is_dropped_and_near_tangency_is_exact() -> None:
    rho, eps = 1.0, 1e-6
    arcs = disk_coverage(
        TRI,
        rho,
        [
            [5.0, -rho],  # exactly tangent to the bottom edge: a single point, dropped
            [5.0, -(rho + eps)],  # just outside
            [5.0, -(rho - eps)],  # just inside: chord 2 sqrt(ρ² - (ρ - ε)²) ≈ 2 sqrt(2ρε)
            [11.0, 0.0],  # exactly ρ from vertex 1, outside both edges' reach: dropped
        ],
    )
    assert arcs.counts().tolist() == [0, 0, 1, 0]
    chord = 2 * math.sqrt(rho**2 - (rho - eps) ** 2)
    assert arcs.covered_length()[2] == pytest.approx(chord, rel=1e-6)
    assert chord == pytest.approx(2 * math.sqrt(2 * rho * eps), rel=1e-6)
    np.testing.assert_allclose(_arcs(arcs, 2), [[5 - chord / 2, 5 + chord / 2]], rtol=1e-9)


def test_long_segments_are_chunked_without_changing_arcs() -> None:
    # 1 km sides, ρ = 0.5: the segment is cut into 1000 query chunks; the arc stays one piece.
    big = ClosedPath.polyline([[0, 0], [1000, 0], [500, 800]])
    arcs = disk_coverage(big, 0.5, [[333.3, 0.3], [0.0, 0.2]])
    half = math.sqrt(0.25 - 0.09)
    np.testing.assert_allclose(_arcs(arcs, 0), [[333.3 - half, 333.3 + half]])
    assert arcs.counts()[1] == 1
    assert arcs.end[1] > big.length  # wraps round vertex 0


@pytest.mark.parametrize(("d", "rho"), [(8.0, 3.0), (10.5, 1.0), (2.0, 9.0)])
def test_circle_covered_length_matches_formula(d: float, rho: float) -> None:
    # Circle radius R, point at distance d from the centre. |γ(φ) - q|² = R² + d² - 2Rd cos φ,
    # so F is |φ| ≤ acos((R² + d² - ρ²) / (2Rd)) and |F| = 2R acos(...) on the true circle.
    R, tol = 10.0, 1e-4
    p = ClosedPath.circle([0, 0], R, tolerance=tol)
    arcs = disk_coverage(p, rho, [[d * math.cos(0.7), d * math.sin(0.7)]])

    def exact(r: float) -> float:
        return 2 * R * math.acos((R**2 + d**2 - r**2) / (2 * R * d))

    # Polyline vs circle: with ε = source_error, the polyline point at polar angle φ is within
    # ε of the circle point at φ, so the polyline's angular set lies between the circle's for
    # ρ - ε and ρ + ε; along a chord spanning Δ = 2π/n, ds/dφ lies in [R cos(Δ/2), R/cos(Δ/2)].
    eps = p.source_error
    cos_half = math.cos(math.pi / p.n_vertices)
    got = float(arcs.covered_length()[0])
    assert exact(rho - eps) * cos_half <= got <= exact(rho + eps) / cos_half
    assert got == pytest.approx(exact(rho), abs=0.02)


def test_empty_inputs_and_errors() -> None:
    none = disk_coverage(SQUARE, 1.0, np.zeros((0, 2)))
    assert none.n_points == 0
    assert none.indptr.tolist() == [0]
    far = disk_coverage(SQUARE, 1.0, [[100.0, 100.0]])
    assert far.indptr.tolist() == [0, 0]
    assert far.to_json_lists() == [[]]
    with pytest.raises(
        InputError, match=r"footprint radius must be a length > 0 m and at most 1e\+09 m"
    ):
        disk_coverage(SQUARE, 0.0, [[0, 0]])
    with pytest.raises(InputError, match=r"points must be an \(N, 2\) array"):
        disk_coverage(SQUARE, 1.0, [0, 0])
    with pytest.raises(
        InputError, match=r"points\[1\] \(nan, 0.0\) must have finite coordinates within"
    ):
        disk_coverage(SQUARE, 1.0, [[0, 0], [float("nan"), 0]])
    with pytest.raises(InputError, match="point index 3 is out of range for 1 points"):
        far.arcs_of(3)


def test_to_json_lists() -> None:
    arcs = disk_coverage(SQUARE, 1.0, [[0.0, 0.0], [2.0, 2.0], [4.0, 0.0]])
    assert arcs.to_json_lists() == [[[15.0, 17.0]], [], [[3.0, 5.0]]]


def test_arrays_are_read_only() -> None:
    arcs = disk_coverage(SQUARE, 1.0, [[0.0, 0.0]])
    for a in (arcs.indptr, arcs.start, arcs.end):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1


# ---------------------------------------------------------------- Φ and τ
def test_cell_overlap_and_tau_by_hand() -> None:
    # Point 0: wrap-around arc [15, 17] = [15, 16] ∪ [0, 1]; point 1: [3, 5].
    arcs = disk_coverage(SQUARE, 1.0, [[0.0, 0.0], [4.0, 0.0]])
    b = [0.0, 0.5, 4.0, 10.0, 16.0]
    phi = arcs.cell_overlap(b).toarray()
    # Cells [0, .5) [.5, 4) [4, 10) [10, 16): point 0 has 0.5, 0.5, 0, 1; point 1 0, 1, 1, 0.
    np.testing.assert_allclose(phi, [[0.5, 0.5, 0.0, 1.0], [0.0, 1.0, 1.0, 0.0]])
    prof = SpeedProfile(b, [1.0, 0.5, 2.0, 4.0])
    # τ_0 = 0.5/1 + 0.5/0.5 + 1/4 = 1.75; τ_1 = 1/0.5 + 1/2 = 2.5.
    np.testing.assert_allclose(arcs.tau(prof), [1.75, 2.5])
    # Breakpoints unrelated to the arcs and to each other: τ is still exact. Constant speed 2:
    np.testing.assert_allclose(arcs.tau(SpeedProfile.constant(16.0, 2.0)), [1.0, 1.0])


def test_cell_overlap_rejects_bad_breakpoints() -> None:
    arcs = disk_coverage(SQUARE, 1.0, [[0.0, 0.0]])
    with pytest.raises(InputError, match="breakpoints must increase strictly from 0 to"):
        arcs.cell_overlap([0.0, 5.0, 15.0])
    with pytest.raises(InputError, match=r"speed profile is for a path of length 10\.0 m"):
        arcs.tau(SpeedProfile.constant(10.0, 1.0))


def test_aligned_breakpoints() -> None:
    arcs = disk_coverage(SQUARE, 1.0, [[0.0, 0.0], [4.0, 0.0], [4.05, 0.0]])
    # Endpoints: 15, 17 → 1; 3, 5; and for (4.05, 0): 3.05 on the bottom edge (its line passes
    # through the point) and 4 + sqrt(1 - 0.05²) on the right edge (0.05 m away).
    e = 4 + math.sqrt(1 - 0.05**2)
    b = aligned_breakpoints(arcs, SQUARE.length)
    np.testing.assert_allclose(b, [0, 1, 3, 3.05, e, 5, 15, 16])
    # On aligned cells every coverage set is a union of whole cells.
    phi = arcs.cell_overlap(b).toarray()
    cell = np.diff(b)
    assert np.all(np.isclose(phi, 0) | np.isclose(phi, cell))
    merged = aligned_breakpoints([arcs], SQUARE.length, merge_tolerance=0.1)
    np.testing.assert_allclose(merged, [0, 1, 3, e, 15, 16])  # clusters {3, 3.05}, {e, 5}
    assert aligned_breakpoints(arcs, 16.0, merge_tolerance=100.0).tolist() == [0.0, 16.0]
    # Plain (m, 2) arrays are accepted too.
    assert aligned_breakpoints([[[2.0, 18.0]]], 16.0).tolist() == [0.0, 2.0, 16.0]


@pytest.mark.parametrize("n", [1, 70, 65_536, 65_537, 3_000_000])
def test_stable_radix_order_matches_numpy(n: int) -> None:
    keys = np.random.default_rng(n).integers(0, n, size=5_000).astype(np.intp)
    np.testing.assert_array_equal(_stable_order(keys, n), np.argsort(keys, kind="stable"))


def test_many_points_share_one_tree_and_stay_exact() -> None:
    # More than 65,536 points exercises the second radix digit of the merge sort; the same
    # points for two paths reuse the cached tree. Oracle: the circle formula of
    # test_circle_covered_length_matches_formula, here for points on a ring around the centre.
    rng = np.random.default_rng(3)
    far = rng.uniform(30, 40, size=(66_000, 2))  # never covered
    ang = rng.uniform(0, 2 * np.pi, 4_000)
    d = rng.uniform(8.5, 11.5, 4_000)
    ring = np.column_stack((d * np.cos(ang), d * np.sin(ang)))  # indices 66,000 and up
    xy = np.vstack((far, ring))
    R, rho = 10.0, 2.0
    p = ClosedPath.circle([0, 0], R, tolerance=1e-4)
    a1 = disk_coverage(p, rho, xy)
    a2 = disk_coverage(p.shifted(1.0), rho, xy)
    assert a1.counts()[:66_000].sum() == 0
    exact = 2 * R * np.arccos((R**2 + d**2 - rho**2) / (2 * R * d))
    # |d length / dρ| = 2ρ / (d sin φ) ≤ 3.3 on this band, times ε = 1e-4, plus chord scaling.
    np.testing.assert_allclose(a1.covered_length()[66_000:], exact, atol=5e-4)
    np.testing.assert_allclose(a2.covered_length(), a1.covered_length(), atol=1e-9)
    assert np.all(a1.counts()[66_000:] == 1)


# ---------------------------------------------------------------- oracle and invariants
def _brute_force(
    vertices: np.ndarray, rho: float, q: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray, float]:
    """Dense sampling of s with its own interpolation: covered length and cyclic run count."""
    closed = np.vstack((vertices, vertices[:1]))
    cum = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))))
    s = (np.arange(n) + 0.5) * (cum[-1] / n)
    pts = np.column_stack((np.interp(s, cum, closed[:, 0]), np.interp(s, cum, closed[:, 1])))
    inside = np.linalg.norm(pts[None, :, :] - q[:, None, :], axis=2) <= rho
    length = inside.sum(axis=1) * (cum[-1] / n)
    runs = np.count_nonzero(inside & ~np.roll(inside, 1, axis=1), axis=1)
    runs = np.where(inside.all(axis=1), 1, runs)
    return length, runs, float(cum[-1] / n)


coords = st.floats(0.0, 10.0, allow_nan=False, width=32)
polylines = st.lists(st.tuples(coords, coords), min_size=3, max_size=8).filter(
    lambda v: len({(round(x, 3), round(y, 3)) for x, y in v}) == len(v)
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    verts=polylines,
    rho=st.floats(0.2, 5.0),
    seed=st.integers(0, 2**32 - 1),
    shift=st.floats(0.0, 1.0),
)
def test_against_brute_force_and_invariants(
    verts: list[tuple[float, float]], rho: float, seed: int, shift: float
) -> None:
    v = np.asarray(verts, dtype=np.float64)
    path = ClosedPath.polyline(v)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-3, 13, size=(40, 2))
    # Include points on vertices and on the path: wrap-around and touching pieces.
    q[:3] = v[:3]
    q[3] = path.point_at(shift * path.length)
    arcs = disk_coverage(path, rho, q)
    _check_layout(arcs)

    n = 20_000
    length, runs, step = _brute_force(path.vertices, rho, q, n)
    got = arcs.covered_length()
    # Each arc end is located to within one sample step by the sampling.
    assert np.all(np.abs(got - length) <= 2 * step * np.maximum(arcs.counts(), 1) + 1e-9)
    # Arc counts agree unless an arc or a gap is too short for the sampling to resolve.
    for i in range(arcs.n_points):
        a = arcs.arcs_of(i)
        if a.shape[0] == 0:
            ok = length[i] == 0 or length[i] <= 2 * step
            assert ok
            continue
        gaps = np.append(a[1:, 0] - a[:-1, 1], a[0, 0] + arcs.length - a[-1, 1])
        resolvable = min(np.min(a[:, 1] - a[:, 0]), np.min(gaps)) > 3 * step
        if resolvable:
            assert a.shape[0] == runs[i]

    # Φ row sums are covered lengths; Φ · slowness is τ; τ ≤ T.
    L = path.length
    cuts = np.sort(rng.uniform(0, L, size=6))
    b = np.concatenate(([0.0], cuts, [L]))
    b = b[np.concatenate(([True], np.diff(b) > 0))]
    b[-1] = L
    phi = arcs.cell_overlap(b)
    np.testing.assert_allclose(phi.sum(axis=1), got, atol=1e-9)
    prof = SpeedProfile(b, rng.uniform(0.2, 3.0, size=b.size - 1))
    tau = arcs.tau(prof)
    np.testing.assert_allclose(phi @ prof.slowness, tau)
    assert np.all(tau <= prof.period * (1 + 1e-12))
    assert np.all(phi.toarray() <= np.diff(b) + 1e-9)

    # Reversing or shifting the path moves the arcs but keeps their measure and number.
    rev = disk_coverage(path.reversed(), rho, q)
    np.testing.assert_allclose(rev.covered_length(), got, atol=1e-9)
    assert rev.counts().tolist() == arcs.counts().tolist()
    sh = disk_coverage(path.shifted(shift * L), rho, q)
    np.testing.assert_allclose(sh.covered_length(), got, atol=1e-9)

    # Aligned cells: every set is a union of whole cells.
    ab = aligned_breakpoints(arcs, L)
    phi_a = arcs.cell_overlap(ab).toarray()
    cell = np.diff(ab)
    assert np.all(np.isclose(phi_a, 0, atol=1e-9) | np.isclose(phi_a, cell, atol=1e-9))
