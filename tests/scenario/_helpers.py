"""Shared scenario documents, writers and comparisons for the scenario tests."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
import yaml

# Square loop of side 6 x 2 around the points: L = 2 * (6 + 2) = 16 m.
SQUARE = [[-1.0, -1.0], [5.0, -1.0], [5.0, 1.0], [-1.0, 1.0]]

MINIMAL: dict[str, Any] = {
    "points": {"xy": [[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]], "production": 0.1},
    "robots": [
        {
            "name": "r1",
            "path": {"waypoints": SQUARE},
            "footprint": {"radius": 1.5},
            "consumption": 2.0,
            "speed": {"min": 0.1, "max": 1.0},
            "basis": {"kind": "rectangular", "count": 40},
            "start": 0.0,
        }
    ],
}


def write_doc(path: Path, doc: dict[str, Any]) -> Path:
    """Write ``doc`` in the format named by ``path``'s suffix."""
    if path.suffix in (".yaml", ".yml"):
        path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    elif path.suffix == ".toml":
        path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    else:
        path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def assert_same_scenario(a: Any, b: Any, *, rtol: float = 1e-12) -> None:
    """Two scenarios describe the same problem (arrays equal up to ``rtol``)."""
    np.testing.assert_allclose(a.points.xy, b.points.xy, rtol=rtol)
    np.testing.assert_allclose(a.points.production, b.points.production, rtol=rtol)
    assert a.avoidance == b.avoidance
    assert len(a.robots) == len(b.robots)
    for ra, rb in zip(a.robots, b.robots, strict=True):
        assert ra.name == rb.name
        np.testing.assert_allclose(ra.path.vertices, rb.path.vertices, rtol=rtol)
        assert ra.path.length == pytest.approx(rb.path.length, rel=rtol)
        assert ra.footprint_radius == rb.footprint_radius
        np.testing.assert_allclose(ra.consumption, rb.consumption, rtol=rtol)
        np.testing.assert_allclose(ra.speed.breakpoints, rb.speed.breakpoints, rtol=rtol)
        np.testing.assert_allclose(ra.speed.v_min, rb.speed.v_min, rtol=rtol)
        np.testing.assert_allclose(ra.speed.v_max, rb.speed.v_max, rtol=rtol)
        assert ra.basis == rb.basis
        assert ra.start == rb.start
        assert ra.body_radius == rb.body_radius
