"""Crossing layouts shared by the avoidance tests (plain scenario documents)."""

from __future__ import annotations

import math
from typing import Any

from persimon.scenario import Scenario, scenario_from_dict


def _robot(name: str, path: dict[str, Any], *, vmax: float = 1.0, start: float = 0.0,
           footprint: float = 0.6, count: int = 12) -> dict[str, Any]:
    return {
        "name": name,
        "path": path,
        "footprint": {"radius": footprint},
        "consumption": 2.0,
        "speed": {"min": 0.2, "max": vmax},
        "basis": {"kind": "rectangular", "count": count},
        "start": start,
        "body_radius": 0.2,
    }


def _doc(robots: list[dict[str, Any]], xy: list[list[float]]) -> dict[str, Any]:
    return {"points": {"xy": xy, "production": 0.05}, "robots": robots}


def two_loops(**kw: Any) -> Scenario:
    """Two circles of radius 2 whose centres are 2.5 m apart: two crossings."""
    a = _robot("a", {"circle": {"center": [0.0, 0.0], "radius": 2.0}, "tolerance": 0.01})
    b = _robot("b", {"circle": {"center": [2.5, 0.0], "radius": 2.0}, "tolerance": 0.01},
               vmax=0.8, start=1.0)
    return scenario_from_dict(_doc([a, b], [[-2.0, 0.0], [4.5, 0.0]]), **kw)


def three_loops() -> Scenario:
    """Three circles of radius 3 through the origin (centres 3 m away at 0°, 120°, 240°)."""
    robots = []
    xy = []
    for i, name in enumerate(("a", "b", "c")):
        ang = 2 * math.pi * i / 3
        c = [3.0 * math.cos(ang), 3.0 * math.sin(ang)]
        robots.append(_robot(name, {"circle": {"center": c, "radius": 3.0}, "tolerance": 0.01},
                             vmax=1.0 - 0.1 * i, start=3.0 * i))
        xy.append([6.0 * math.cos(ang), 6.0 * math.sin(ang)])
    return scenario_from_dict(_doc(robots, xy))


def figure_eight_waypoints(n: int = 64, a: float = 3.0, b: float = 1.5) -> list[list[float]]:
    """Lemniscate of Gerono ``(a sin t, b sin 2t)``: one self-crossing at the origin."""
    return [[a * math.sin(2 * math.pi * k / n), b * math.sin(4 * math.pi * k / n)]
            for k in range(n)]


def eight_and_circle() -> Scenario:
    """A figure-eight against a circle around its self-crossing (four crossings)."""
    e = _robot("eight", {"waypoints": figure_eight_waypoints()}, start=0.5)
    c = _robot("circle", {"circle": {"center": [0.0, 0.0], "radius": 1.6}, "tolerance": 0.01},
               vmax=0.7)
    return scenario_from_dict(_doc([e, c], [[2.0, 0.5], [-2.0, 0.5]]))
