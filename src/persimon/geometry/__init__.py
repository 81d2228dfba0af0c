"""Closed paths parametrised by arc length, and the exact coverage arcs of disk footprints."""

from persimon.geometry._path import ClosedPath

__all__ = ["ClosedPath"]
