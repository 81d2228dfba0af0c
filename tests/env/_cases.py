"""Scenarios shared by the environment tests."""

from __future__ import annotations

from typing import Any

# Two robots on squares (L = 16 m and 8 m) over five points: the scenario of
# tests/sim/test_scenario_level.py, plus a speed limit that changes along the path of "a".
DOC: dict[str, Any] = {
    "points": {"xy": [[2.0, 0.3], [4.0, 2.0], [2.0, 3.7], [0.3, 2.0], [2.0, 2.0]],
               "production": 0.1},
    "robots": [
        {"name": "a", "path": {"waypoints": [[0, 0], [4, 0], [4, 4], [0, 4]]},
         "footprint": {"radius": 0.8}, "consumption": 2.0, "speed": {"min": 0.1, "max": 1.0},
         "start": 3.0, "basis": {"kind": "rectangular", "count": 8}},
        {"name": "b", "path": {"waypoints": [[1, 1], [3, 1], [3, 3], [1, 3]]},
         "footprint": {"radius": 1.2}, "consumption": 1.0, "speed": {"min": 0.1, "max": 1.0},
         "basis": {"kind": "rectangular", "count": 6}},
    ],
}
