"""Motion along a path: speed profiles, drivable profiles and trajectories ``s(t)``."""

from persimon.motion._drivable import DrivableProfile, per_cell
from persimon.motion._profile import SpeedProfile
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
