"""Motion along a path: speed profiles, drivable profiles and trajectories ``s(t)``.

``SpeedProfile`` and ``DrivableProfile`` (what a solve builds) are imported with the package;
the rest on first use, so a solve does not pay for the trajectory and stop-and-go modules.
"""

from __future__ import annotations

import importlib as _importlib
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any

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

_LAZY = {
    "Leg": "_stopgo",
    "braking_start": "_stopgo",
    "span_time": "_stopgo",
    "Trajectory": "_trajectory",
    "project_onto_path": "_projection",
}


def __getattr__(name: str) -> _Any:
    if name in _LAZY:
        value = getattr(_importlib.import_module(f"persimon.motion.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    msg = f"module 'persimon.motion' has no attribute {name!r}"
    raise AttributeError(msg)
