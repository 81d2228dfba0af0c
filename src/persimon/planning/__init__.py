"""Designing a deployment: a design check of a scenario, and planned closed paths.

:func:`check_design` finds, before any solve, the points no robot covers or can stabilise,
the share of each path inside collision zones and the waiting it implies, starts inside a
zone, cells shorter than the braking distance and paths farther from their curve than asked.
"""

from persimon.planning._check import (
    CheckItem,
    DesignCheck,
    check_design,
    uncovered_points,
    zone_share,
)

__all__ = ["CheckItem", "DesignCheck", "check_design", "uncovered_points", "zone_share"]
