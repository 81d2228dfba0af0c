"""Array layer of closed polylines: hand-computed values on a 3-4-5 triangle."""

from __future__ import annotations

import numpy as np
import pytest

from persimon.geometry import _polyline as pl

# Triangle (0,0) → (3,0) → (3,4) → back: sides 3, 4, 5, so L = 12.
TRI = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])


def test_lengths_and_cumulative() -> None:
    assert pl.segment_lengths(TRI).tolist() == [3.0, 4.0, 5.0]
    assert pl.cumulative_length(TRI).tolist() == [0.0, 3.0, 7.0, 12.0]
    assert pl.segment_vectors(TRI)[2].tolist() == [-3.0, -4.0]


@pytest.mark.parametrize(
    ("s", "expected"),
    [(0.0, 0.0), (12.0, 0.0), (-1.0, 11.0), (25.5, 1.5), (-1e-300, 0.0), (-12.0, 0.0)],
)
def test_wrap_is_half_open(s: float, expected: float) -> None:
    out = float(pl.wrap(s, 12.0))
    assert out == pytest.approx(expected)
    assert 0.0 <= out < 12.0


def test_locate_vertex_belongs_to_outgoing_segment() -> None:
    k, off = pl.locate(pl.cumulative_length(TRI), [0.0, 3.0, 7.0, 6.999, 12.0])
    assert k.tolist() == [0, 1, 2, 1, 0]
    assert off.tolist() == pytest.approx([0.0, 0.0, 0.0, 3.999, 0.0])


def test_point_tangent_heading_broadcast() -> None:
    cum = pl.cumulative_length(TRI)
    s = np.array([[1.5, 5.0], [9.5, -1.0]])
    p = pl.point_at(TRI, cum, s)
    assert p.shape == (2, 2, 2)
    # s = 9.5 is 2.5 m along the hypotenuse from (3,4) towards (0,0): (3,4) - 0.5 (3,4).
    np.testing.assert_allclose(p, [[[1.5, 0.0], [3.0, 2.0]], [[1.5, 2.0], [0.6, 0.8]]])
    t = pl.tangent_at(TRI, cum, s)
    np.testing.assert_allclose(np.linalg.norm(t, axis=-1), 1.0)
    np.testing.assert_allclose(t[1, 0], [-0.6, -0.8])
    h = pl.heading_at(TRI, cum, [0.0, 3.0, 7.0])
    np.testing.assert_allclose(h, [0.0, np.pi / 2, np.arctan2(-4.0, -3.0)])
