"""Motion along a path: speed profiles, drivable profiles and trajectories ``s(t)``.

``SpeedProfile`` and ``DrivableProfile`` (what a solve builds) are imported with the package;
the rest on first use, so a solve does not pay for the trajectory and stop-and-go modules.
"""

from __future__ import annotations

from typing import TYPE_CHECKING as _TYPE_CHECKING

from persimon._lazy import lazy_exports as _lazy_exports
from persimon.motion._drivable import DrivableProfile, per_cell
from persimon.motion._profile import SpeedProfile

if _TYPE_CHECKING:
    from persimon.motion._projection import project_onto_path
    from persimon.motion._stopgo import Leg, braking_start, span_time
    from persimon.motion._trajectory import Trajectory

__all__ = [
    "DrivableProfile",
    "Leg",
    "SpeedProfile",
    "Trajectory",
    "braking_start",
    "per_cell",
    "project_onto_path",
    "span_time",
]

__getattr__ = _lazy_exports(__name__, {
    "Leg": "persimon.motion._stopgo",
    "braking_start": "persimon.motion._stopgo",
    "span_time": "persimon.motion._stopgo",
    "Trajectory": "persimon.motion._trajectory",
    "project_onto_path": "persimon.motion._projection",
})
