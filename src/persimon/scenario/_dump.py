"""Writing a scenario back to a file in its explicit form."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from persimon._io import atomic_write, to_jsonable
from persimon.errors import ScenarioError
from persimon.scenario._load import SUFFIXES
from persimon.scenario._model import Robot, Scenario

__all__ = ["dump_scenario", "scenario_to_dict"]


def _speed_dict(robot: Robot) -> dict[str, Any]:
    lim = robot.speed
    widths = np.diff(lim.breakpoints)
    # The base limits are the (min, max, max_accel, max_decel) set holding on the greatest
    # length; every other piece becomes an override, so reading the file back gives the same
    # pieces. An infinite acceleration limit is "no limit" and is not written.
    keys = ("min", "max", "max_accel", "max_decel")
    rows = list(
        zip(
            lim.v_min.tolist(),
            lim.v_max.tolist(),
            lim.max_accel.tolist(),
            lim.max_decel.tolist(),
            strict=True,
        )
    )
    pairs: dict[tuple[float, ...], float] = {}
    for row, w in zip(rows, widths.tolist(), strict=True):
        pairs[row] = pairs.get(row, 0.0) + w
    base = max(pairs, key=lambda k: pairs[k])
    out: dict[str, Any] = {k: v for k, v in zip(keys, base, strict=True) if np.isfinite(v)}
    overrides = []
    for k, row in enumerate(rows):
        if row == base:
            continue
        o: dict[str, Any] = {"from": float(lim.breakpoints[k]), "to": float(lim.breakpoints[k + 1])}
        for key, value, ref in zip(keys, row, base, strict=True):
            if value != ref:
                if not np.isfinite(value):
                    msg = (
                        f"robot {robot.name!r}: a stretch without the acceleration limit "
                        f"{key} = {ref:g} m/s² of the rest of the path cannot be written"
                    )
                    raise ScenarioError(msg)
                o[key] = value
        overrides.append(o)
    if overrides:
        out["overrides"] = overrides
    return out


def _robot_dict(robot: Robot) -> dict[str, Any]:
    c = robot.consumption
    consumption: Any = float(c[0]) if np.all(c == c[0]) else c.tolist()
    basis: dict[str, Any] = {"kind": robot.basis.kind}
    if robot.basis.kind in ("rectangular", "bspline"):
        basis["count"] = robot.basis.count
    if robot.basis.kind == "bspline":
        basis["degree"] = robot.basis.degree
    if robot.basis.kind == "aligned":
        basis["merge_tolerance"] = robot.basis.merge_tolerance
    out: dict[str, Any] = {
        "name": robot.name,
        "path": {"waypoints": np.asarray(robot.path.vertices).tolist()},
        "footprint": {"radius": robot.footprint_radius},
        "consumption": consumption,
        "speed": _speed_dict(robot),
        "basis": basis,
        "start": robot.start,
        "body_radius": robot.body_radius,
        "model": dataclasses.asdict(robot.model),
    }
    if robot.laps_per_period is not None:
        out["laps_per_period"] = robot.laps_per_period
    return out


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The scenario in the explicit form of the file schema (plain Python types).

    What is kept exactly: point coordinates and production (as lists), each robot's name,
    footprint radius, consumption (a scalar when constant), speed limits (the most common
    ``min``/``max`` pair plus one override per other piece), basis, start, body radius, and the
    avoidance settings. A smooth path (circle, spline, ...) is written as the waypoints of its
    polyline, so its curvature is not kept; the lateral-acceleration limit it implied is kept as
    speed overrides. Reading the result gives an equal scenario.

    Examples
    --------
    >>> from persimon.scenario import scenario_from_dict
    >>> doc = {"points": {"xy": [[0, 0]], "production": 0.1},
    ...        "robots": [{"name": "r1", "path": {"waypoints": [[-1, -1], [1, -1], [0, 1]]},
    ...                    "footprint": {"radius": 1.0}, "consumption": 2.0,
    ...                    "speed": {"min": 0.1, "max": 1.0}}]}
    >>> out = scenario_to_dict(scenario_from_dict(doc))
    >>> out["points"], out["robots"][0]["speed"]
    ({'xy': [[0.0, 0.0]], 'production': [0.1]}, {'min': 0.1, 'max': 1.0})
    """
    pts = scenario.points
    a = scenario.avoidance
    out: dict[str, Any] = {
        "points": {"xy": pts.xy.tolist(), "production": pts.production.tolist()},
        "robots": [_robot_dict(r) for r in scenario.robots],
        "avoidance": {
            "safety_distance": a.safety_distance,
            "braking_deceleration": a.braking_deceleration,
            "reaction_latency": a.reaction_latency,
        }
        | ({} if a.min_gap is None else {"min_gap": a.min_gap}),
    }
    fm = scenario.field_model
    if fm.is_kalman:
        assert fm.process_noise is not None
        assert fm.measurement_noise is not None
        out["field"] = {
            "model": "kalman",
            "process_noise": fm.process_noise.tolist(),
            "measurement_noise": fm.measurement_noise.tolist(),
        }
    return out


def dump_scenario(scenario: Scenario, path: str | os.PathLike[str]) -> Path:
    """Write ``scenario_to_dict(scenario)`` as YAML, TOML or JSON (by suffix), atomically."""
    p = Path(path)
    fmt = SUFFIXES.get(p.suffix.lower())
    data = to_jsonable(scenario_to_dict(scenario))
    if fmt == "yaml":
        text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    elif fmt == "json":
        text = json.dumps(data, indent=1, allow_nan=False) + "\n"
    elif fmt == "toml":
        try:
            import tomli_w
        except ImportError as e:  # pragma: no cover - tomli-w ships with persimon's test extras
            msg = "writing TOML scenario files needs the tomli-w package (pip install tomli-w)"
            raise ScenarioError(msg) from e
        text = tomli_w.dumps(data)
    else:
        msg = (
            f"{p}: unsupported scenario file suffix {p.suffix or '(none)'!r} "
            "(expected .yaml, .yml, .toml or .json)"
        )
        raise ScenarioError(msg)

    def write(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return atomic_write(p, write)
