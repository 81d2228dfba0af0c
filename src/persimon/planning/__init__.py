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
from persimon.planning._partition import balanced_partition, capacity
from persimon.planning._plan import STYLES, PlannedPaths, plan_paths
from persimon.planning._tours import cell_centres, lanes_tour, loop_tour, tsp_order

__all__ = [
    "STYLES",
    "CheckItem",
    "DesignCheck",
    "PlannedPaths",
    "balanced_partition",
    "capacity",
    "cell_centres",
    "check_design",
    "lanes_tour",
    "loop_tour",
    "plan_paths",
    "tsp_order",
    "uncovered_points",
    "zone_share",
]
