"""Closed paths parametrised by arc length, and the exact coverage arcs of disk footprints."""

from persimon.geometry._coverage import CoverageArcs, aligned_breakpoints, disk_coverage
from persimon.geometry._path import ClosedPath

__all__ = ["ClosedPath", "CoverageArcs", "aligned_breakpoints", "disk_coverage"]
