"""The sweep parameters: each a name, a check of its value, and how it changes a point.

A parameter either edits the scenario (``scenario`` hook, on the frozen model) or sets a
setting of the point's solve/simulate (``setting`` name); the table :data:`PARAMETERS` is the
only place that knows them, so a new parameter is one entry.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from persimon.errors import InputError
from persimon.scenario import BasisSpec, Points, Scenario, SpeedLimits

__all__ = ["PARAMETERS", "Parameter", "apply_scenario_parameters"]


def _positive(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v <= 0:
        msg = f"{name} must be a number > 0 (got {v!r})"
        raise InputError(msg)
    return float(v)


def _nonneg(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v < 0:
        msg = f"{name} must be a number >= 0 (got {v!r})"
        raise InputError(msg)
    return float(v)


def _number(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
        msg = f"{name} must be a finite number (got {v!r})"
        raise InputError(msg)
    return float(v)


def _count(name: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        msg = f"{name} must be an integer >= 0 (got {v!r})"
        raise InputError(msg)
    return int(v)


def _choice(options: tuple[str, ...]) -> Callable[[str, Any], str]:
    def check(name: str, v: Any) -> str:
        if v not in options:
            msg = f"{name} must be one of {', '.join(options)} (got {v!r})"
            raise InputError(msg)
        return str(v)

    return check


def _names(name: str, v: Any) -> tuple[str, ...]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list | tuple) or not v or not all(isinstance(x, str) for x in v):
        msg = f"{name} must be a non-empty list of robot names (got {v!r})"
        raise InputError(msg)
    return tuple(v)


def _scale_production(sc: Scenario, v: Any) -> Scenario:
    pts = Points(sc.points.xy, sc.points.production * float(v))
    return dataclasses.replace(sc, points=pts)


def _robots(sc: Scenario, fn: Callable[[Any], dict[str, Any]]) -> Scenario:
    return dataclasses.replace(sc, robots=tuple(dataclasses.replace(r, **fn(r))
                                                for r in sc.robots))


def _limits(r: Any, lo: float | None, hi: float | None) -> SpeedLimits:
    s = r.speed
    v_min = np.full(s.v_min.size, lo) if lo is not None else s.v_min
    v_max = np.full(s.v_max.size, hi) if hi is not None else s.v_max
    return SpeedLimits(s.breakpoints, v_min, v_max)


def _positive_int(name: str, v: Any) -> int:
    if _count(name, v) < 1:
        msg = f"{name} must be an integer >= 1 (got {v!r})"
        raise InputError(msg)
    return int(v)


def _basis(b: BasisSpec, **change: Any) -> BasisSpec:
    kind = change.get("kind", b.kind)
    count = change.get("count", b.count)
    if kind != "aligned" and count is None:
        count = BasisSpec().count  # an aligned basis has no count: the default one
    return dataclasses.replace(b, kind=kind, count=count)


def _subset(sc: Scenario, names: Any) -> Scenario:
    for n in names:
        sc.robot(n)  # a ScenarioError naming the known robots
    return dataclasses.replace(sc, robots=tuple(r for r in sc.robots if r.name in names))


@dataclass(frozen=True)
class Parameter:
    """One sweep parameter: its value check and what it changes."""

    check: Callable[[str, Any], Any]
    scenario: Callable[[Scenario, Any], Scenario] | None = None
    help: str = ""


PARAMETERS: dict[str, Parameter] = {
    "production_scale": Parameter(_positive, _scale_production,
                                  "multiplies the design production of every point"),
    "footprint_radius": Parameter(_positive, lambda sc, v: _robots(
        sc, lambda r: {"footprint_radius": float(v)}), "every robot's footprint radius, m"),
    "speed_min": Parameter(_nonneg, lambda sc, v: _robots(
        sc, lambda r: {"speed": _limits(r, float(v), None)}), "every robot's v_min, m/s"),
    "speed_max": Parameter(_positive, lambda sc, v: _robots(
        sc, lambda r: {"speed": _limits(r, None, float(v))}), "every robot's v_max, m/s"),
    "consumption": Parameter(_nonneg, lambda sc, v: _robots(
        sc, lambda r: {"consumption": np.full(sc.n_points, float(v))}),
        "every robot's consumption rate at every point, field units/s"),
    "robots": Parameter(_names, _subset, "the robots that take part (a list of names)"),
    "basis_kind": Parameter(_choice(("rectangular", "aligned", "bspline")), lambda sc, v: _robots(
        sc, lambda r: {"basis": _basis(r.basis, kind=v)}), "every robot's controller basis"),
    "basis_count": Parameter(_positive_int, lambda sc, v: _robots(
        sc, lambda r: {"basis": _basis(r.basis, count=v)}), "number of basis functions"),
    "objective": Parameter(_choice(("margin", "minmax")), None, "solve --objective"),
    "policy": Parameter(_choice(("fcfs", "tightest-margin")), None,
                        "supervisor policy (with avoid_collisions)"),
    "random_production": Parameter(_positive, None,
                                   "rate scale k of compound Poisson production"),
    "random_production_seed": Parameter(_count, None, "seed of the random deposits"),
    "true_production_error": Parameter(_number, None,
                                       "additive error e of the true production p + e, /s"),
    "true_production_error_margin": Parameter(
        _number, None, "the same error as a multiple of the solved margin B: e = x B"),
}


def apply_scenario_parameters(sc: Scenario, values: dict[str, Any]) -> Scenario:
    """The scenario with the scenario-editing parameters of ``values`` applied, in table
    order (so ``robots`` and the per-robot edits commute)."""
    for name, par in PARAMETERS.items():
        if par.scenario is not None and name in values:
            sc = par.scenario(sc, values[name])
    return sc
