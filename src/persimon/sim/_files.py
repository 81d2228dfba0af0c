"""Simulation files: JSON (``.json``) and NumPy archives (``.npz``)."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from persimon._io import atomic_write, to_jsonable, write_json
from persimon.errors import InputError, SolutionFileError
from persimon.motion import Trajectory
from persimon.sim._result import SimulationResult

__all__ = ["load_simulation", "simulation_to_dict", "write_simulation"]

FORMAT = "persimon-simulation"
VERSION = 1


def simulation_to_dict(
    result: SimulationResult, *, robot_extra: Mapping[str, Mapping[str, Any]] | None = None
) -> dict[str, Any]:
    """The JSON document of a result (see docs/simulation.md for every key)."""
    extra = robot_extra or {}
    robots = []
    for name, tr in zip(result.robot_names, result.trajectories, strict=True):
        entry: dict[str, Any] = {"name": name, "trajectory": tr.to_dict()}
        entry.update(extra.get(name, {}))
        robots.append(entry)
    doc: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "method": result.method,
        "t_start": result.t_start,
        "duration": result.duration,
        "peak_field": result.peak_field,
        "final_field": result.final_field,
        "peak_per_point": result.peak_per_point,
        "peak_time": result.peak_time,
        "times": result.times,
        "max_field": result.max_field,
        "events": {"coverage": result.n_coverage_events, "deposits": result.n_deposits},
        "dt": result.dt,
        "metadata": result.metadata,
        "robots": robots,
    }
    if result.snapshots is not None:
        doc["snapshot_times"] = result.snapshot_times
        doc["snapshots"] = result.snapshots
    return doc


def write_simulation(
    path: str | os.PathLike[str],
    result: SimulationResult,
    *,
    robot_extra: Mapping[str, Mapping[str, Any]] | None = None,
) -> Path:
    """Write ``result`` atomically as JSON, or as ``.npz`` when the name ends in ``.npz``.

    ``robot_extra`` adds keys per robot name (e.g. ``stops``, ``min_distance``).
    """
    target = Path(path)
    doc = simulation_to_dict(result, robot_extra=robot_extra)
    if target.suffix.lower() != ".npz":
        return write_json(target, doc)
    arrays: dict[str, Any] = {}
    scalars: dict[str, Any] = {}
    for k, v in doc.items():
        if isinstance(v, np.ndarray):
            arrays[k] = v
        elif k != "robots":
            scalars[k] = v
    robots_meta = []
    for r, entry in enumerate(doc["robots"]):
        tr = entry["trajectory"]
        for key in ("t", "s", "v", "a"):
            arrays[f"robot{r}_{key}"] = np.asarray(tr[key])
        meta = {k: v for k, v in entry.items() if k != "trajectory"}
        meta["length"] = tr["length"]
        robots_meta.append(meta)
    scalars["robots"] = robots_meta
    arrays["meta"] = np.array(json.dumps(to_jsonable(scalars), allow_nan=False))

    def write(p: Path) -> None:
        with p.open("wb") as fh:
            np.savez_compressed(fh, **arrays)

    return atomic_write(target, write)


def _arr(doc: Mapping[str, Any], key: str, where: str) -> np.ndarray:
    if key not in doc or doc[key] is None:
        msg = f"{where}: missing key {key!r}; expected a persimon simulation file"
        raise SolutionFileError(msg)
    try:
        return np.asarray(doc[key], dtype=np.float64)
    except (TypeError, ValueError) as e:
        msg = f"{where}: {key} must be a list of numbers"
        raise SolutionFileError(msg) from e


def load_simulation(path: str | os.PathLike[str]) -> SimulationResult:
    """Read a file written by :func:`write_simulation` (JSON or ``.npz``)."""
    p = Path(path)
    where = str(p)
    from persimon._io import check_input_file, read_input_text

    if not p.exists():
        msg = f"simulation file {where} does not exist"
        raise SolutionFileError(msg)
    try:
        check_input_file(p, "simulation file")  # no folders, devices, huge files
    except InputError as e:
        raise SolutionFileError(str(e)) from None
    try:
        if p.suffix.lower() == ".npz":
            with np.load(p, allow_pickle=False) as z:
                doc: dict[str, Any] = json.loads(str(z["meta"]))
                for k in z.files:
                    if k != "meta" and not k.startswith("robot"):
                        doc[k] = z[k]
                robots = []
                for r, meta in enumerate(doc.get("robots", [])):
                    traj = {k: z[f"robot{r}_{k}"] for k in ("t", "s", "v", "a")
                            if f"robot{r}_{k}" in z.files}
                    robots.append({**meta, "trajectory": {**traj, "length": meta["length"]}})
                doc["robots"] = robots
        else:
            doc = json.loads(read_input_text(p, "simulation file"))
    except FileNotFoundError as e:
        msg = f"simulation file {where} does not exist"
        raise SolutionFileError(msg) from e
    except (OSError, ValueError, KeyError) as e:
        msg = f"simulation file {where} cannot be read: {e}"
        raise SolutionFileError(msg) from e
    if not isinstance(doc, dict) or "robots" not in doc:
        msg = f"{where}: expected a JSON object with 'robots' (a persimon simulation file)"
        raise SolutionFileError(msg)
    names, trs = [], []
    for r, entry in enumerate(doc["robots"]):
        try:
            tr = entry["trajectory"]
            # v and a (speed after each knot, acceleration on each piece) since the
            # drivable motion; older files have t and s only (piecewise-linear s(t)).
            has_va = tr.get("v") is not None and tr.get("a") is not None
            trs.append(
                Trajectory(
                    np.asarray(tr["t"]),
                    np.asarray(tr["s"]),
                    float(tr["length"]),
                    np.asarray(tr["v"]) if has_va else None,
                    np.asarray(tr["a"]) if has_va else None,
                )
            )
            names.append(str(entry["name"]))
        except (KeyError, TypeError, InputError) as e:
            msg = f"{where}: robots[{r}].trajectory is invalid: {e}"
            raise SolutionFileError(msg) from e
    ev = doc.get("events", {}) or {}
    snaps: Sequence[Any] | None = doc.get("snapshots")
    return SimulationResult(
        duration=float(doc.get("duration", 0.0)),
        peak_field=float(doc.get("peak_field", 0.0)),
        final_field=_arr(doc, "final_field", where),
        peak_per_point=_arr(doc, "peak_per_point", where),
        times=_arr(doc, "times", where),
        max_field=_arr(doc, "max_field", where),
        robot_names=tuple(names),
        trajectories=tuple(trs),
        t_start=float(doc.get("t_start", 0.0)),
        peak_time=None if doc.get("peak_time") is None else _arr(doc, "peak_time", where),
        n_coverage_events=int(ev.get("coverage", 0)),
        n_deposits=int(ev.get("deposits", 0)),
        method=str(doc.get("method", "exact")),
        dt=None if doc.get("dt") is None else float(doc["dt"]),
        snapshot_times=None if snaps is None else _arr(doc, "snapshot_times", where),
        snapshots=None if snaps is None else _arr(doc, "snapshots", where),
        metadata=dict(doc.get("metadata", {}) or {}),
    )
