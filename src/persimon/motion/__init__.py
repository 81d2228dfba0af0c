"""Motion along a path: speed profiles and time-parametrised trajectories ``s(t)``."""

from persimon.motion._profile import SpeedProfile
from persimon.motion._trajectory import Trajectory, project_onto_path

__all__ = ["SpeedProfile", "Trajectory", "project_onto_path"]
