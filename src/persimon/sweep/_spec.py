"""Sweep files: a base scenario and a grid or a seeded random sample of parameters."""

from __future__ import annotations

import hashlib
import itertools
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from persimon.errors import InputError
from persimon.sweep._parameters import PARAMETERS

__all__ = ["SweepPoint", "SweepSpec", "load_sweep", "sweep_from_dict"]

_SETTINGS = {"duration": 600.0, "avoid_collisions": False, "policy": "fcfs", "samples": 500}
_KEYS = {"scenario", "grid", "sample", *_SETTINGS}


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep: its index, parameter values and a key of everything it uses."""

    index: int
    values: dict[str, Any]
    key: str


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A validated sweep.

    Attributes
    ----------
    scenario_path : Path
        The base scenario file.
    parameters : tuple of str
        The swept parameter names, in :data:`PARAMETERS` order (the table's columns).
    points : tuple of SweepPoint
        Every point, in order.
    duration : float
        Seconds simulated per point.
    avoid_collisions : bool
        Plan with the stop-and-go waiting and simulate under the supervisor.
    policy : str
        Supervisor policy.
    samples : int
        Sample times of each simulation.
    """

    scenario_path: Path
    parameters: tuple[str, ...]
    points: tuple[SweepPoint, ...]
    duration: float
    avoid_collisions: bool
    policy: str
    samples: int
    settings: dict[str, Any] = field(default_factory=dict)


def _value_list(where: str, name: str, v: Any) -> list[Any]:
    if not isinstance(v, list) or not v:
        msg = f"{where}.{name} must be a non-empty list of values (got {v!r})"
        raise InputError(msg)
    return [PARAMETERS[name].check(f"{where}.{name}[{i}]", x) for i, x in enumerate(v)]


def _check_name(where: str, name: Any) -> str:
    if name not in PARAMETERS:
        msg = (f"{where}: unknown parameter {name!r} (expected one of "
               f"{', '.join(PARAMETERS)})")
        raise InputError(msg)
    return str(name)


def _draw(where: str, name: str, dist: Any, rng: np.random.Generator, n: int) -> list[Any]:
    """``n`` values of one parameter: ``{uniform: [a, b]}``, ``{integers: [a, b]}`` (b
    excluded), ``{choice: [...]}`` or a list (a choice)."""
    if isinstance(dist, list):
        dist = {"choice": dist}
    if not isinstance(dist, dict) or len(dist) != 1:
        msg = (f"{where}.{name} must be {{uniform: [a, b]}}, {{integers: [a, b]}}, "
               f"{{choice: [...]}} or a list (got {dist!r})")
        raise InputError(msg)
    (kind, arg), = dist.items()
    if kind == "choice":
        opts = _value_list(where, name, arg)
        return [opts[int(i)] for i in rng.integers(0, len(opts), n)]
    if kind in ("uniform", "integers"):
        ok = (isinstance(arg, list) and len(arg) == 2
              and all(isinstance(x, int | float) and not isinstance(x, bool) for x in arg))
        if not ok or not arg[0] < arg[1]:
            msg = f"{where}.{name}.{kind} must be [low, high] with low < high (got {arg!r})"
            raise InputError(msg)
        raw = (rng.uniform(arg[0], arg[1], n) if kind == "uniform"
               else rng.integers(int(arg[0]), int(arg[1]), n))
        return [PARAMETERS[name].check(f"{where}.{name}", x.item()) for x in raw]
    msg = f"{where}.{name}: unknown distribution {kind!r} (expected uniform, integers, choice)"
    raise InputError(msg)


def sweep_from_dict(doc: Any, base_dir: str | os.PathLike[str] = ".") -> SweepSpec:
    """Validate a sweep document (see ``docs/sweep.md``)."""
    if not isinstance(doc, dict):
        msg = f"sweep: must be a mapping with keys scenario and grid or sample (got {doc!r})"
        raise InputError(msg)
    unknown = sorted(set(doc) - _KEYS)
    if unknown:
        msg = f"sweep: unknown key {unknown[0]!r} (expected one of {', '.join(sorted(_KEYS))})"
        raise InputError(msg)
    if not isinstance(doc.get("scenario"), str):
        msg = f"sweep.scenario must be the path of the base scenario (got {doc.get('scenario')!r})"
        raise InputError(msg)
    path = Path(base_dir) / doc["scenario"]
    if not path.is_file():
        msg = f"sweep.scenario: no file {path}"
        raise InputError(msg)
    settings = {k: doc.get(k, v) for k, v in _SETTINGS.items()}
    dur = settings["duration"]
    if isinstance(dur, bool) or not isinstance(dur, int | float) or not dur > 0:
        msg = f"sweep.duration must be a time > 0 s (got {dur!r})"
        raise InputError(msg)
    if not isinstance(settings["avoid_collisions"], bool):
        msg = f"sweep.avoid_collisions must be true or false (got {settings['avoid_collisions']!r})"
        raise InputError(msg)
    if settings["policy"] not in ("fcfs", "tightest-margin"):
        msg = f"sweep.policy must be fcfs or tightest-margin (got {settings['policy']!r})"
        raise InputError(msg)
    smp = settings["samples"]
    if isinstance(smp, bool) or not isinstance(smp, int) or smp < 2:
        msg = f"sweep.samples must be an integer >= 2 (got {smp!r})"
        raise InputError(msg)
    if ("grid" in doc) == ("sample" in doc):
        msg = "sweep: give exactly one of grid (all combinations) or sample (random draws)"
        raise InputError(msg)
    rows: list[dict[str, Any]]
    if "grid" in doc:
        grid = doc["grid"]
        if not isinstance(grid, dict) or not grid:
            msg = f"sweep.grid must map parameter names to lists of values (got {grid!r})"
            raise InputError(msg)
        names = [_check_name("sweep.grid", n) for n in grid]
        lists = [_value_list("sweep.grid", n, grid[n]) for n in names]
        rows = [dict(zip(names, combo, strict=True)) for combo in itertools.product(*lists)]
    else:
        smp_doc = doc["sample"]
        if not isinstance(smp_doc, dict) or set(smp_doc) - {"count", "seed", "parameters"}:
            msg = "sweep.sample must have keys count, seed and parameters"
            raise InputError(msg)
        n, seed, pars = smp_doc.get("count"), smp_doc.get("seed", 0), smp_doc.get("parameters")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            msg = f"sweep.sample.count must be an integer >= 1 (got {n!r})"
            raise InputError(msg)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            msg = f"sweep.sample.seed must be an integer >= 0 (got {seed!r})"
            raise InputError(msg)
        if not isinstance(pars, dict) or not pars:
            msg = "sweep.sample.parameters must map parameter names to distributions"
            raise InputError(msg)
        names = [_check_name("sweep.sample.parameters", p) for p in pars]
        # One child generator per parameter (in file order): adding a parameter does not
        # change the draws of the others.
        kids = np.random.SeedSequence(seed).spawn(len(names))
        cols = [_draw("sweep.sample.parameters", p, pars[p], np.random.default_rng(k), n)
                for p, k in zip(names, kids, strict=True)]
        rows = [dict(zip(names, vals, strict=True)) for vals in zip(*cols, strict=True)]
    ordered = tuple(p for p in PARAMETERS if p in names)
    if "random_production_seed" in ordered and "random_production" not in ordered:
        msg = ("sweep: random_production_seed needs random_production (the rate scale of the "
               "random deposits) in the grid or sample")
        raise InputError(msg)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    points = []
    for i, values in enumerate(rows):
        blob = json.dumps([digest, settings, {k: values[k] for k in ordered}], sort_keys=True,
                          default=list)
        points.append(SweepPoint(i, values, hashlib.sha256(blob.encode()).hexdigest()[:16]))
    return SweepSpec(path, ordered, tuple(points), float(dur), bool(settings["avoid_collisions"]),
                     str(settings["policy"]), int(smp), settings)


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a sweep file (YAML or JSON); the scenario path is relative to it."""
    import yaml

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        msg = f"cannot read the sweep file {p}: {e.strerror or e}"
        raise InputError(msg) from e
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        msg = f"{p}: not valid YAML: {' '.join(str(e).split())}"
        raise InputError(msg) from e
    try:
        return sweep_from_dict(doc, p.parent)
    except InputError as e:
        msg = f"{p}: {e}"
        raise InputError(msg) from e
