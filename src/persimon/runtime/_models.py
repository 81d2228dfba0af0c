"""Robot models in the runtime: one tracker per platform, looked up by the model's kind.

Every tracker has the same small interface: ``step(reference, dt)``, ``error(reference)``
(m), and the pose ``x, y`` (m), ``theta`` (rad), ``xi`` (speed, m/s).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from persimon.runtime._quadrotor import PointMassTracker
from persimon.runtime._tracking import DFLTracker, Pose, TrackerGains

__all__ = ["TRACKERS", "make_tracker"]


def _unicycle(model: Any, x: float, y: float, heading: float, speed: float,
              gains: TrackerGains) -> Any:
    return DFLTracker(Pose(x, y, heading, speed), gains)


def _quadrotor(model: Any, x: float, y: float, heading: float, speed: float,
               gains: TrackerGains) -> Any:
    return PointMassTracker(x, y, speed * math.cos(heading), speed * math.sin(heading),
                            float(model.acceleration_bound), gains)


#: Tracker factory per robot model kind.
TRACKERS: dict[str, Callable[..., Any]] = {"unicycle": _unicycle, "quadrotor": _quadrotor}


def make_tracker(model: Any, x: float, y: float, heading: float, speed: float,
                 gains: TrackerGains) -> Any:
    """The tracker of ``model`` (``None``: a unicycle) starting at this pose and speed."""
    kind = "unicycle" if model is None else str(model.kind)
    return TRACKERS[kind](model, x, y, heading, speed, gains)
