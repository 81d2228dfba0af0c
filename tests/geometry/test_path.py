"""ClosedPath constructors, error bounds (checked by dense sampling) and queries."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest
import shapely
from scipy.interpolate import CubicSpline
from scipy.spatial import cKDTree

from persimon.errors import ScenarioError
from persimon.geometry import ClosedPath


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    u = np.clip(np.sum((p - a) * d, axis=-1) / np.sum(d * d, axis=-1), 0.0, 1.0)
    return np.linalg.norm(p - (a + u[..., None] * d), axis=-1)


def _dense_distance(curve_xy: np.ndarray, path: ClosedPath) -> float:
    """Hausdorff distance between a densely sampled curve and the polyline (both ways).

    Curve → polyline: exact distances of 20,000 curve samples to the polyline (the distance
    to a chord peaks smoothly mid-piece, so 20 or more samples per piece find the peak).
    Polyline → curve: distances of 20,000 polyline samples to the dense curve ring, through
    the nearest dense sample and its two adjacent chords (the dense ring is itself off the
    curve by a negligible sagitta).
    """
    stride = max(1, curve_xy.shape[0] // 20_000)
    d1 = float(
        np.max(
            shapely.distance(shapely.points(curve_xy[::stride]), shapely.LinearRing(path.vertices))
        )
    )
    s = np.linspace(0.0, path.length, 20_000, endpoint=False)
    pts = path.point_at(s)
    _, j = cKDTree(curve_xy).query(pts)
    n = curve_xy.shape[0]
    prev, nxt = curve_xy[(j - 1) % n], curve_xy[(j + 1) % n]
    d2 = float(
        np.max(
            np.minimum(
                _point_segment_distance(pts, prev, curve_xy[j]),
                _point_segment_distance(pts, curve_xy[j], nxt),
            )
        )
    )
    return max(d1, d2)


# ---------------------------------------------------------------- polyline
def test_polyline_drops_duplicates_and_closing_vertex() -> None:
    p = ClosedPath.polyline([[0, 0], [0, 0], [4, 0], [4, 3], [4, 3], [0, 3], [0, 0]])
    assert p.vertices.tolist() == [[0, 0], [4, 0], [4, 3], [0, 3]]
    assert p.cumulative.tolist() == [0, 4, 7, 11, 14]
    assert p.length == 14.0
    assert p.source_error == 0.0
    assert p.curvature is None
    # Corners are kinks: curvature 0 everywhere, heading jumps at the vertex.
    assert p.curvature_at([0.0, 4.0, 5.5]).tolist() == [0.0, 0.0, 0.0]
    assert p.heading_at([3.999, 4.0]).tolist() == pytest.approx([0.0, math.pi / 2])


@pytest.mark.parametrize(
    ("waypoints", "message"),
    [
        ([[0, 0], [1, 0], [0, 0]], r"path needs at least 3 distinct waypoints \(got 2\)"),
        ([[1, 1]] * 5, r"path needs at least 3 distinct waypoints \(got 1\)"),
        ([[0, 0], [1, 0], [1, float("nan")]], r"waypoints\[2\] must be finite"),
        ([0, 1, 2, 3], r"waypoints must be a list of \[x, y\] pairs"),
    ],
)
def test_polyline_errors(waypoints: list, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        ClosedPath.polyline(waypoints)


def test_frozen_and_read_only() -> None:
    src = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    p = ClosedPath.polyline(src)
    src[0, 0] = 99.0  # the path holds its own copy
    assert p.vertices[0, 0] == 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.length = 3.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        p.vertices[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        p.cumulative[0] = 1.0


def test_segments() -> None:
    p = ClosedPath.polyline([[0, 0], [2, 0], [2, 1]])
    seg = p.segments()
    assert seg.shape == (3, 2, 2)
    assert seg[1].tolist() == [[2, 0], [2, 1]]
    assert seg[2].tolist() == [[2, 1], [0, 0]]


# ---------------------------------------------------------------- circle
@pytest.mark.parametrize("tol", [1e-1, 1e-3, 1e-5])
def test_circle_error_bound_and_length(tol: float) -> None:
    R = 5.0
    p = ClosedPath.circle([1.0, -2.0], R, tolerance=tol)
    n = p.n_vertices
    # Inscribed n-gon: distance to the circle is its sagitta R (1 - cos(π/n)); n is the fewest
    # sides meeting the tolerance, so n - 1 sides would not.
    assert p.source_error == pytest.approx(R * (1 - math.cos(math.pi / n)))
    assert p.source_error <= tol
    assert R * (1 - math.cos(math.pi / (n - 1))) > tol
    assert p.length == pytest.approx(2 * n * R * math.sin(math.pi / n))
    np.testing.assert_allclose(np.hypot(*(p.vertices - [1.0, -2.0]).T), R)
    np.testing.assert_allclose(p.curvature_at([0.0, 1.0, 7.0]), 1 / R)
    # Counterclockwise: heading at s=0 (outgoing from (R, 0)) points up-left.
    assert p.tangent_at(0.0)[1] > 0


def test_smaller_tolerance_means_more_vertices() -> None:
    a = ClosedPath.circle([0, 0], 3.0, tolerance=1e-2)
    b = ClosedPath.circle([0, 0], 3.0, tolerance=1e-4)
    assert b.n_vertices > a.n_vertices
    assert b.source_error < a.source_error


@pytest.mark.parametrize("bad", [0.0, -1.0, float("inf")])
def test_circle_rejects_bad_values(bad: float) -> None:
    with pytest.raises(
        ScenarioError, match=r"circle radius must be a length at least 1e-06 m and at most 1e\+09 m"
    ):
        ClosedPath.circle([0, 0], bad)
    with pytest.raises(
        ScenarioError, match=r"circle tolerance must be a length > 0 m and at most 1e\+09 m"
    ):
        ClosedPath.circle([0, 0], 1.0, tolerance=bad)


# ---------------------------------------------------------------- ellipse
@pytest.mark.parametrize("tol", [1e-2, 1e-4])
def test_ellipse_within_tolerance_by_dense_sampling(tol: float) -> None:
    a, b, ang = 6.0, 2.0, 0.4
    p = ClosedPath.ellipse([3.0, 1.0], a, b, ang, tolerance=tol)
    t = np.linspace(0, 2 * np.pi, 100_000, endpoint=False)
    loc = np.column_stack((a * np.cos(t), b * np.sin(t)))
    rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    curve = np.array([3.0, 1.0]) + loc @ rot.T
    dist = _dense_distance(curve, p)
    assert dist <= p.source_error * (1 + 1e-3) + 1e-9
    assert p.source_error <= tol
    # The sampler is not wasteful: the error bound is within a factor ~2 of the tolerance.
    assert p.source_error > tol / 3
    # Start at the end of the a axis; curvature at a vertex of the ellipse is a/b² there.
    np.testing.assert_allclose(p.vertices[0], [3.0 + a * math.cos(ang), 1.0 + a * math.sin(ang)])
    assert p.curvature is not None
    assert p.curvature[0] == pytest.approx(a / b**2)
    assert p.curvature.min() == pytest.approx(b / a**2, rel=1e-6)  # at the b-axis vertex


# ---------------------------------------------------------------- rounded rectangle
def test_rounded_rectangle_length_error_and_curvature() -> None:
    w, h, r, tol = 8.0, 4.0, 1.0, 1e-4
    p = ClosedPath.rounded_rectangle([0, 0], w, h, r, tolerance=tol)
    assert p.source_error <= tol
    exact = 2 * (w - 2 * r) + 2 * (h - 2 * r) + 2 * math.pi * r
    # Chords of the corners are shorter than the arcs, by at most 2π r (1 - cos(φ/2)) relative.
    assert exact - 1e-3 < p.length < exact
    # Dense oracle: the exact stadium-like curve as a shapely buffer of the inner rectangle.
    inner = shapely.box(-w / 2 + r, -h / 2 + r, w / 2 - r, h / 2 - r)
    curve = shapely.get_coordinates(inner.buffer(r, quad_segs=4096).exterior)[:-1]
    assert _dense_distance(curve, p) <= p.source_error + 1e-6
    # s = 0 at the middle of the bottom edge, counterclockwise; straight: curvature 0;
    # middle of the first corner arc: 1/r.
    np.testing.assert_allclose(p.point_at(0.0), [0.0, -h / 2])
    assert float(p.curvature_at(1.0)) == 0.0
    s_arc = (w / 2 - r) + 0.25 * math.pi * r
    assert float(p.curvature_at(s_arc)) == pytest.approx(1 / r)


def test_rounded_rectangle_limits() -> None:
    sharp = ClosedPath.rounded_rectangle([1, 1], 2.0, 1.0, 0.0, angle=math.pi / 2)
    assert sharp.n_vertices == 5  # the bottom-edge midpoint where s = 0, and 4 corners
    assert sharp.length == pytest.approx(6.0)
    assert sharp.curvature is None
    disk = ClosedPath.rounded_rectangle([0, 0], 2.0, 2.0, 1.0, tolerance=1e-4)
    np.testing.assert_allclose(np.hypot(*disk.vertices.T), 1.0)
    assert disk.curvature is not None
    np.testing.assert_allclose(disk.curvature, 1.0)  # no edges: no curvature jumps
    stadium = ClosedPath.rounded_rectangle([0, 0], 4.0, 2.0, 1.0, tolerance=1e-4)
    assert stadium.curvature is not None
    # s = 1 + π/2: where the two right-hand corners meet (the right edge has length 0).
    assert float(stadium.curvature_at(1 + math.pi / 2)) == pytest.approx(1.0)
    assert np.all(np.diff(disk.cumulative) > 0)
    with pytest.raises(ScenarioError, match="corner_radius must be between 0 and"):
        ClosedPath.rounded_rectangle([0, 0], 2.0, 1.0, 0.6)


# ---------------------------------------------------------------- spline
CONTROL = np.array([[0, 0], [10, 0], [12, 6], [5, 3], [0, 10], [-3, 4]], dtype=float)


@pytest.mark.parametrize("tol", [1e-2, 1e-4])
def test_spline_within_tolerance_by_dense_sampling(tol: float) -> None:
    p = ClosedPath.spline(np.vstack((CONTROL, CONTROL[:1])), tolerance=tol)
    # Independent construction of the documented curve: periodic cubic spline in the
    # chord-length parameter.
    closed = np.vstack((CONTROL, CONTROL[:1]))
    t = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))))
    cs = CubicSpline(t, closed, bc_type="periodic")
    curve = cs(np.linspace(0, t[-1], 200_000, endpoint=False))
    assert _dense_distance(curve, p) <= p.source_error * (1 + 1e-2) + 1e-9
    assert p.source_error <= tol
    # The control points are vertices (the curve interpolates them).
    for c in CONTROL:
        assert np.min(np.linalg.norm(p.vertices - c, axis=1)) < 1e-12
    # Curvature from the spline's derivatives at vertex 0.
    d1, d2 = cs(0.0, 1), cs(0.0, 2)
    kappa0 = (d1[0] * d2[1] - d1[1] * d2[0]) / np.linalg.norm(d1) ** 3
    assert p.curvature is not None
    assert p.curvature[0] == pytest.approx(kappa0)


def test_spline_arc_length_parametrisation() -> None:
    p = ClosedPath.spline(CONTROL, tolerance=1e-4)
    closed = np.vstack((CONTROL, CONTROL[:1]))
    t = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))))
    cs = CubicSpline(t, closed, bc_type="periodic")
    dense = cs(np.linspace(0, t[-1], 400_001))
    curve_length = float(np.sum(np.linalg.norm(np.diff(dense, axis=0), axis=1)))
    # The polyline is inscribed: shorter than the curve, by at most κ² h³ / 24 per piece.
    assert 0 < curve_length - p.length < 1e-4 * curve_length
    # Vertices are samples of the curve itself.
    _, j = cKDTree(dense).query(p.vertices)
    assert np.max(np.linalg.norm(dense[j] - p.vertices, axis=1)) < 1e-4
    # s is arc length along the polyline: |γ(s₂) - γ(s₁)| <= |s₂ - s₁|, equal within a segment.
    s = np.linspace(0, p.length, 1000)
    step = np.linalg.norm(np.diff(p.point_at(s), axis=0), axis=1)
    assert np.all(step <= s[1] - s[0] + 1e-12)
    k = 3
    a, b = p.cumulative[k] + 0.1 * np.diff(p.cumulative)[k], p.cumulative[k + 1]
    assert np.linalg.norm(p.point_at(b) - p.point_at(a)) == pytest.approx(b - a)


def test_spline_needs_three_points() -> None:
    with pytest.raises(ScenarioError, match=r"at least 3 distinct control points \(got 2\)"):
        ClosedPath.spline([[0, 0], [1, 1], [0, 0]])


# ---------------------------------------------------------------- reversed / shifted
def test_reversed_and_shifted() -> None:
    p = ClosedPath.ellipse([0, 0], 3.0, 1.0, tolerance=1e-3)
    s = np.linspace(0, p.length, 37)
    r = p.reversed()
    assert r.length == pytest.approx(p.length)
    np.testing.assert_allclose(r.point_at(r.length - s), p.point_at(s), atol=1e-9)
    assert r.curvature is not None
    assert p.curvature is not None
    assert r.curvature[1] == -p.curvature[-1]
    for s0 in (0.0, 1.234, p.cumulative[5]):
        q = p.shifted(s0)
        assert q.length == pytest.approx(p.length)
        np.testing.assert_allclose(q.point_at(s[:-1]), p.point_at(s0 + s[:-1]), atol=1e-9)


# ---------------------------------------------------------------- limits
@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: ClosedPath.circle([0, 0], 1.0, tolerance=1e-300), "needs more than 2000000"),
        (lambda: ClosedPath.circle([1e10, 0], 1.0), r"within ±1e\+09 m"),
        (lambda: ClosedPath.ellipse([0, 0], 1.0, 1e-300), r"ellipse b must be a length at least"),
        (lambda: ClosedPath.ellipse([0, 0], 2.0, 1.0, float("nan")), "finite angle"),
        (lambda: ClosedPath.spline([[0, 0], [1, 0], [1, 1]], tolerance=1e-300), "needs more"),
        (lambda: ClosedPath.spline([[0, 0], [1, 0], [1, 1e-300], [0, 1]]), "too close for"),
        (
            lambda: ClosedPath.spline([[0, 0], [1, 0], [0, 1e-9], [1, 1e-9]]),
            r"turn of radius .* sharper than 1e-06 m",
        ),
        (lambda: ClosedPath.polyline([[0, 0], [1, 0], [1, 1e-300]]), "too close to tell apart"),
        (lambda: ClosedPath.polyline([[0, 0], [1, 0], [1, 1e300]]), r"within ±1e\+09 m"),
    ],
)
def test_out_of_range_inputs_are_clean_errors(build: Callable[[], object], message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        build()


def test_thin_ellipse_refines_only_at_its_tips() -> None:
    # Aspect ratio 1e6: curvature 1e6 /m at the tips, 1e-12 /m at the flanks. The fewest pieces
    # any sampling needs is about ∫ sqrt(κ / 8 tol) ds = sqrt(ab) ∫ (a² sin² t + b² cos² t)^(-1/4)
    # dt / sqrt(8 tol), a few thousand here.
    p = ClosedPath.ellipse([0, 0], 1e6, 1.0, tolerance=1e-6)
    assert p.source_error <= 1e-6
    assert p.n_vertices < 10_000
