"""The embedded demo: a three-robot scenario solved, simulated, drawn and reported.

``persimon demo --out DIR`` runs :func:`run_demo`.
"""

from persimon.demo._pipeline import (
    DEMO_SCENARIO,
    DemoResult,
    constant_max_speed_profiles,
    demo_scenario,
    demo_scenario_text,
    run_demo,
)

__all__ = [
    "DEMO_SCENARIO",
    "DemoResult",
    "constant_max_speed_profiles",
    "demo_scenario",
    "demo_scenario_text",
    "run_demo",
]
