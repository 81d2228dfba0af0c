"""Scenario files and the frozen scenario model.

A scenario file (YAML, TOML or JSON; schema in ``docs/scenario.md``) lists points of interest
with their production rates and robots with their closed paths, footprints, consumption rates,
speed limits and controller bases. :func:`load_scenario` validates it (one-line
:class:`~persimon.errors.ScenarioError` with a field path on bad input) and builds a frozen
:class:`Scenario`; :func:`check_coverable` finds what no controller can fix.
"""

from persimon.scenario._check import check_coverable
from persimon.scenario._dump import dump_scenario, scenario_to_dict
from persimon.scenario._load import load_scenario, scenario_from_dict
from persimon.scenario._model import (
    AvoidanceSettings,
    BasisSpec,
    FieldModel,
    Points,
    Robot,
    Scenario,
)
from persimon.scenario._robot_models import QuadrotorModel, UnicycleModel
from persimon.scenario._speed import SpeedLimits

__all__ = [
    "AvoidanceSettings",
    "BasisSpec",
    "FieldModel",
    "Points",
    "QuadrotorModel",
    "Robot",
    "Scenario",
    "SpeedLimits",
    "UnicycleModel",
    "check_coverable",
    "dump_scenario",
    "load_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
]
