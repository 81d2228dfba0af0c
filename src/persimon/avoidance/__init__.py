"""Collision avoidance by stop and go: zones, the supervisor, and margin accounting.

:func:`find_zones` cuts the paths into collision zones (theory §5); :func:`supervise` runs the
exact discrete-event supervisor that decides who waits at which stop point;
:func:`guaranteed_margin` bounds the waiting per lap and the stability margin that survives
it; :func:`plan_with_avoidance` plans controllers whose guaranteed margin stays positive.
The formats and the no-deadlock argument are in ``docs/avoidance.md``.
"""

from persimon.avoidance._distance import min_distance_exact
from persimon.avoidance._supervisor import (
    POLICIES,
    Stop,
    SupervisedRun,
    Supervisor,
    supervise,
)
from persimon.avoidance._zones import (
    ZONES_FORMAT,
    Zone,
    ZoneMember,
    braking_distance,
    find_zones,
    find_zones_on_paths,
    zones_from_json,
    zones_to_json,
)

__all__ = [
    "POLICIES",
    "ZONES_FORMAT",
    "Stop",
    "SupervisedRun",
    "Supervisor",
    "Zone",
    "ZoneMember",
    "braking_distance",
    "find_zones",
    "find_zones_on_paths",
    "min_distance_exact",
    "supervise",
    "zones_from_json",
    "zones_to_json",
]
