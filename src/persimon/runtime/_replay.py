"""Replay a runtime log as a simulation result (for ``persimon simulate``-style consumers)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from persimon.errors import SolutionFileError
from persimon.runtime._field import FieldIntegrator, Track
from persimon.runtime._monitor import LOG_FORMAT, MAX_GAP, clearance_matrix

__all__ = ["replay_log"]


def _records(path: Path) -> list[dict[str, Any]]:
    from persimon._io import read_input_text

    try:
        lines = read_input_text(path, "runtime log").splitlines()
    except (OSError, UnicodeDecodeError, ValueError) as e:
        msg = f"runtime log {path} cannot be read: {e}"
        raise SolutionFileError(msg) from e
    out = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError as e:
            if i == len(lines) - 1:
                break  # a run killed mid-write leaves a torn last line: ignore it
            msg = f"runtime log {path}: line {i + 1} is not JSON ({e})"
            raise SolutionFileError(msg) from e
    if not out or out[0].get("type") != "header" or out[0].get("format") != LOG_FORMAT:
        msg = (f"runtime log {path}: the first record must be the header with format "
               f"{LOG_FORMAT!r}; expected a log written by persimon run --log")
        raise SolutionFileError(msg)
    return out


def replay_log(path: str | os.PathLike[str], scenario: Any = None, *,
               dt: float | None = None, snapshots: int = 121) -> Any:
    """The :class:`~persimon.sim.SimulationResult` of a runtime log.

    The field is recomputed from the logged poses (the same fixed-step integration as the
    monitor, so the log alone is enough even if the run was killed before its summary);
    each robot's trajectory is its reference arc length ``s(t)``, made non-decreasing across
    restarts (a restarted agent continues at its start position on a later lap).

    Parameters
    ----------
    path : path
        JSON-lines log of ``persimon run --log``.
    scenario : Scenario, optional
        Default: loaded from the path in the log header.
    dt : float, optional
        Field step (simulated s); default: the monitor's.
    snapshots : int
        Number of evenly spaced whole-field snapshots to keep (for the animation; 0: none).

    Returns
    -------
    SimulationResult
        ``method == "runtime"``; ``metadata`` has the minimum separations and clearances.
    """
    from persimon.motion import Trajectory
    from persimon.scenario import load_scenario
    from persimon.sim import SimulationResult

    p = Path(path)
    recs = _records(p)
    head = recs[0]
    if scenario is None:
        scenario = load_scenario(head["scenario"])
    names = [r.name for r in scenario.robots]
    if list(head["robots"]) != names:
        msg = (f"runtime log {p}: robots {head['robots']} do not match the scenario's {names}")
        raise SolutionFileError(msg)
    tracks = {n: Track() for n in names}
    incs: dict[str, int] = {}
    offset: dict[str, float] = dict.fromkeys(names, 0.0)
    lengths = {r.name: float(r.path.length) for r in scenario.robots}
    for rec in recs:
        if rec.get("type") != "pose" or rec.get("robot") not in tracks or not rec["t"]:
            continue
        name, tr = rec["robot"], tracks[rec["robot"]]
        inc = int(rec.get("inc", 0))
        if name in incs and inc != incs[name] and tr.s:
            # New incarnation: shift by whole laps so that s never decreases.
            L = lengths[name]
            gap = tr.s[-1] - (rec["s"][0] + offset[name])
            offset[name] += max(0.0, np.ceil(gap / L)) * L
        incs[name] = inc
        tr.extend(rec["t"], rec["x"], rec["y"], [s + offset[name] for s in rec["s"]],
                  seg=inc)
    duration = float(head["duration"])
    last = max((tr.t[-1] for tr in tracks.values() if tr.t), default=0.0)
    duration = min(duration, last) if last > 0 else duration
    consumption = np.stack([np.asarray(r.consumption, dtype=np.float64)
                            for r in scenario.robots])
    fi = FieldIntegrator(scenario.points.xy, scenario.points.production, consumption,
                         [float(r.footprint_radius) for r in scenario.robots],
                         dt=float(dt or head.get("dt", 0.05)),
                         max_gap=MAX_GAP,
                         snapshot_times=np.linspace(0.0, duration, snapshots)
                         if snapshots > 0 else None)
    fi.advance(duration, [tracks[n] for n in names])
    trajectories = []
    for n in names:
        tr = tracks[n]
        if len(tr.t) < 2:
            msg = f"runtime log {p}: robot {n!r} has fewer than 2 pose samples"
            raise SolutionFileError(msg)
        s = np.maximum.accumulate(np.asarray(tr.s))
        times = np.asarray(tr.t)
        if times[0] > 0.0:
            # The first sample is taken one step after t = 0, where the robot was at rest at
            # its first sampled position (to within one step): consumers expect [0, duration].
            times, s = np.concatenate(([0.0], times)), np.concatenate(([s[0]], s))
        trajectories.append(Trajectory(times, s, lengths[n]))
    clear = clearance_matrix(scenario)
    seps = {}
    for i, a in enumerate(names):
        for j in range(i + 1, len(names)):
            d = float(fi.min_distance[i, j])
            seps[f"{a}-{names[j]}"] = {"distance": d if np.isfinite(d) else None,
                                       "clearance": float(clear[i, j])}
    return SimulationResult(
        duration=fi.t, peak_field=fi.peak_field, final_field=fi.Z, peak_per_point=fi.peak,
        times=np.asarray(fi.times), max_field=np.asarray(fi.max_field),
        robot_names=tuple(names), trajectories=tuple(trajectories), method="runtime",
        dt=fi.dt,
        snapshot_times=np.asarray(fi.snap_times) if fi.snap_times else None,
        snapshots=np.asarray(fi.snapshots) if fi.snapshots else None,
        metadata={"log": str(p), "session": head.get("session"),
                            "speedup": head["speedup"], "min_separation": seps})
