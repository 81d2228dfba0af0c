"""Writing scenarios back: file -> model -> file -> model round trips in every format."""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from persimon.errors import ScenarioError
from persimon.scenario import dump_scenario, load_scenario, scenario_from_dict, scenario_to_dict

from ._helpers import assert_same_scenario, write_doc

FORMATS = [".yaml", ".toml", ".json"]

finite = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)
positive = st.floats(0.05, 5.0, allow_nan=False, allow_infinity=False)


@st.composite
def scenario_docs(draw: st.DrawFn) -> dict[str, Any]:
    """Valid scenario documents in the minimal form plus the keys that round-trip exactly."""
    n = draw(st.integers(1, 6))
    xy = draw(st.lists(st.tuples(finite, finite), min_size=n, max_size=n))
    production: Any = draw(
        st.one_of(st.floats(0.0, 3.0), st.lists(st.floats(0.0, 3.0), min_size=n, max_size=n))
    )
    robots = []
    for r in range(draw(st.integers(1, 3))):
        # A star-shaped loop: sorted distinct angles, radii >= 0.5, so vertices are distinct.
        m = draw(st.integers(3, 7))
        angles = sorted(
            draw(st.lists(st.floats(0.0, 2 * math.pi - 0.1), min_size=m, max_size=m, unique=True))
        )
        if min(np.diff(angles), default=1.0) < 1e-3:
            angles = list(np.linspace(0.0, 2 * math.pi, m, endpoint=False))
        radii = draw(st.lists(st.floats(0.5, 10.0), min_size=m, max_size=m))
        cx, cy = draw(finite), draw(finite)
        wp = [
            [cx + rad * math.cos(a), cy + rad * math.sin(a)]
            for a, rad in zip(angles, radii, strict=True)
        ]
        closed = np.array(wp + wp[:1])
        L = float(np.sum(np.hypot(*np.diff(closed, axis=0).T)))  # perimeter, independently
        vmin = draw(st.floats(0.05, 1.0))
        vmax = vmin + draw(st.floats(0.0, 2.0))
        speed: dict[str, Any] = {"min": vmin, "max": vmax}
        overrides = []
        for _ in range(draw(st.integers(0, 2))):
            a, b = draw(st.floats(0.0, 0.99)), draw(st.floats(0.0, 0.99))
            if abs(a - b) < 1e-3:
                continue
            o: dict[str, Any] = {"from": a * L, "to": b * L}
            o["max"] = vmin + draw(st.floats(0.0, 1.0))  # never below the base minimum
            overrides.append(o)
        if overrides:
            speed["overrides"] = overrides
        consumption: Any = draw(
            st.one_of(st.floats(0.0, 5.0), st.lists(st.floats(0.0, 5.0), min_size=n, max_size=n))
        )
        basis = draw(
            st.sampled_from(
                [
                    {"kind": "rectangular", "count": 7},
                    {"kind": "aligned", "merge_tolerance": 1e-5},
                    {"kind": "bspline", "count": 9, "degree": 2},
                ]
            )
        )
        robots.append(
            {
                "name": f"robot-{r}",
                "path": {"waypoints": wp},
                "footprint": {"radius": draw(positive)},
                "consumption": consumption,
                "speed": speed,
                "basis": basis,
                "start": draw(st.floats(0.0, 0.99)) * L,
                "body_radius": draw(positive),
            }
        )
    doc: dict[str, Any] = {
        "points": {"xy": [list(p) for p in xy], "production": production},
        "robots": robots,
    }
    if draw(st.booleans()):
        doc["avoidance"] = {
            "safety_distance": draw(st.floats(0.0, 1.0)),
            "braking_deceleration": draw(positive),
            "reaction_latency": draw(st.floats(0.0, 1.0)),
        }
    return doc


@given(scenario_docs(), st.sampled_from(FORMATS), st.sampled_from(FORMATS))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_round_trip_file_model_file_model(doc: dict[str, Any], fmt1: str, fmt2: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        first = load_scenario(write_doc(Path(tmp) / f"a{fmt1}", doc))
        out = dump_scenario(first, Path(tmp) / f"b{fmt2}")
        second = load_scenario(out)
        assert_same_scenario(first, second)
        # After one write the explicit form is a fixed point.
        assert scenario_to_dict(second) == scenario_to_dict(first)


def test_smooth_path_round_trip_keeps_the_lateral_limit(
    tmp_path: Path, doc: dict[str, Any], same: Callable[..., None]
) -> None:
    doc["robots"][0]["path"] = {"circle": {"center": [2, 0], "radius": 3.0}, "tolerance": 1e-2}
    doc["robots"][0]["speed"] = {
        "min": 0.1,
        "max": 5.0,
        "lateral_acceleration": 1.0,
        "overrides": [{"from": 1.0, "to": 2.0, "max": 0.5}],
    }
    sc = scenario_from_dict(doc)
    back = load_scenario(dump_scenario(sc, tmp_path / "s.yaml"))
    same(sc, back)
    # sqrt(1 * 3) caps the maximum away from the override; the curvature itself is not kept.
    assert back.robots[0].speed.v_max.max() == pytest.approx(math.sqrt(3.0))
    assert back.robots[0].path.curvature is None


def test_explicit_form(doc: dict[str, Any]) -> None:
    doc["robots"][0]["consumption"] = [1.0, 2.0, 3.0]
    out = scenario_to_dict(scenario_from_dict(doc))
    assert out["points"] == {
        "xy": [[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]],
        "production": [0.1, 0.1, 0.1],
    }
    r = out["robots"][0]
    assert r["path"] == {"waypoints": [[-1.0, -1.0], [5.0, -1.0], [5.0, 1.0], [-1.0, 1.0]]}
    assert r["consumption"] == [1.0, 2.0, 3.0]
    assert r["basis"] == {"kind": "rectangular", "count": 40}
    assert out["avoidance"] == {
        "safety_distance": 0.1,
        "braking_deceleration": 1.0,
        "reaction_latency": 0.1,
    }
    json.dumps(out, allow_nan=False)  # plain types only


def test_overrides_written_for_non_base_pieces(doc: dict[str, Any]) -> None:
    doc["robots"][0]["speed"] = {
        "min": 0.1,
        "max": 1.0,
        "overrides": [{"from": 15.0, "to": 1.0, "max": 0.4}],
    }
    speed = scenario_to_dict(scenario_from_dict(doc))["robots"][0]["speed"]
    # The wrap-around stretch is written as its two pieces [0, 1) and [15, 16).
    assert speed == {
        "min": 0.1,
        "max": 1.0,
        "overrides": [{"from": 0.0, "to": 1.0, "max": 0.4}, {"from": 15.0, "to": 16.0, "max": 0.4}],
    }


@pytest.mark.parametrize("suffix", FORMATS)
def test_dump_is_readable_text(tmp_path: Path, doc: dict[str, Any], suffix: str) -> None:
    path = dump_scenario(scenario_from_dict(doc), tmp_path / f"out{suffix}")
    text = path.read_text()
    if suffix == ".yaml":
        assert yaml.safe_load(text)["robots"][0]["name"] == "r1"
    assert "r1" in text
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"out{suffix}"]  # no temp files left


def test_dump_unsupported_suffix_writes_nothing(tmp_path: Path, doc: dict[str, Any]) -> None:
    with pytest.raises(ScenarioError, match=r"unsupported scenario file suffix '\.xml'"):
        dump_scenario(scenario_from_dict(doc), tmp_path / "out.xml")
    assert list(tmp_path.iterdir()) == []
