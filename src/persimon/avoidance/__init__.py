"""Collision avoidance by stop and go: zones, the supervisor, and margin accounting.

:func:`find_zones` cuts the paths into collision zones (theory §5); :func:`supervise` runs the
exact discrete-event supervisor that decides who waits at which stop point;
:func:`guaranteed_margin` bounds the waiting per lap and the stability margin that survives
it; :func:`plan_with_avoidance` (details: :func:`avoidance_plan`) plans controllers whose
guaranteed margin stays positive.
The formats and the no-deadlock argument are in ``docs/avoidance.md``.
"""

from persimon.avoidance._distance import min_distance_exact
from persimon.avoidance._margin import (
    AvoidancePlan,
    avoidance_plan,
    brake_stretches,
    constant_speed_guarantee,
    fastest_profiles,
    guaranteed_margin,
    holding_times,
    margin_with_waiting,
    plan_with_avoidance,
    robot_margins,
    slowest_profiles,
    worst_case_waiting,
    zone_waiting_bounds,
)
from persimon.avoidance._supervisor import (
    Braking,
    Stop,
    SupervisedRun,
    Supervisor,
    braking_of,
    supervise,
)
from persimon.avoidance._zones import (
    Zone,
    ZoneMember,
    braking_distance,
    clearances,
    find_zones,
    find_zones_on_paths,
    zones_from_json,
    zones_to_json,
)

__all__ = [
    "AvoidancePlan",
    "Braking",
    "Stop",
    "SupervisedRun",
    "Supervisor",
    "Zone",
    "ZoneMember",
    "avoidance_plan",
    "brake_stretches",
    "braking_distance",
    "braking_of",
    "clearances",
    "constant_speed_guarantee",
    "fastest_profiles",
    "find_zones",
    "find_zones_on_paths",
    "guaranteed_margin",
    "holding_times",
    "margin_with_waiting",
    "min_distance_exact",
    "plan_with_avoidance",
    "robot_margins",
    "slowest_profiles",
    "supervise",
    "worst_case_waiting",
    "zone_waiting_bounds",
    "zones_from_json",
    "zones_to_json",
]
