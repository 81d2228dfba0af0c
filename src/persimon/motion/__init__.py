"""Motion along a path: speed profiles and time-parametrised trajectories ``s(t)``."""

from persimon.motion._profile import SpeedProfile

__all__ = ["SpeedProfile"]
