"""An independent check of a runtime log: reads the JSON lines itself, imports no runtime code.

Separation: at every pose sample time two robots share (agents sample every 0.1 simulated s
on the same clock), their centre distance is at least the pair's clearance from the header.
Waiting: per robot and lap, the time its logged reference stood still is at most the
worst-case time lost per lap, computed here from the scenario, the solution file and the
zone table of the header with ``persimon.avoidance`` (the central model), plus the request
lead allowance of the distributed protocol (docs/runtime.md), bounded by
``request_lead × speedup × v_max / v_min`` per other zone member.
"""

from __future__ import annotations

import itertools
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from persimon.avoidance import braking_of, worst_case_waiting, zones_from_json
from persimon.controllers import load_solution
from persimon.motion import DrivableProfile, SpeedProfile
from persimon.scenario import load_scenario


def read(log: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in log.read_text(encoding="utf-8").splitlines() if line]


def samples(recs: list[dict[str, Any]]) -> dict[str, list[tuple[float, float, float, float, int]]]:
    """(t, x, y, s, incarnation) per robot, time-sorted, duplicates dropped."""
    out: dict[str, dict[float, tuple[float, float, float, float, int]]] = defaultdict(dict)
    for r in recs:
        if r["type"] == "pose":
            for t, x, y, s in zip(r["t"], r["x"], r["y"], r["s"], strict=True):
                out[r["robot"]][round(t, 6)] = (t, x, y, s, r["inc"])
    return {n: [d[k] for k in sorted(d)] for n, d in out.items()}


def check_separation(log: Path) -> float:
    """Smallest (distance − clearance) over all pairs and shared sample times; asserts >= 0."""
    recs = read(log)
    header = recs[0]
    sm = samples(recs)
    worst = math.inf
    for c in header["clearance"]:
        a, b = c["robots"]
        pa = {round(t, 6): (x, y) for t, x, y, _, _ in sm.get(a, [])}
        pb = {round(t, 6): (x, y) for t, x, y, _, _ in sm.get(b, [])}
        common = sorted(pa.keys() & pb.keys())
        assert len(common) > 100, (a, b, len(common))
        d = np.array([math.dist(pa[k], pb[k]) for k in common])
        gap = float(d.min() - c["distance"])
        assert gap >= 0.0, (a, b, float(d.min()), c["distance"])
        worst = min(worst, gap)
    return worst


def lost_bounds(header: dict[str, Any], request_lead: float) -> dict[str, float]:
    """Worst-case time lost per lap (s), from the central model and the lead allowance."""
    sc = load_scenario(header["scenario"])
    sol = load_solution(header["solution"], sc)
    zones = zones_from_json(header["zones"])
    brk = braking_of(sc)
    motions = {}
    vmax, vmin = {}, {}
    for r, rs in zip(sc.robots, sol.robots, strict=True):
        L = float(r.path.length)
        p = SpeedProfile(np.append(rs.profile.breakpoints[:-1], L), rs.profile.speed)
        b = brk[r.name]
        motions[r.name] = DrivableProfile(p, max_accel=b.acceleration, max_decel=b.deceleration)
        vmax[r.name], vmin[r.name] = float(p.speed.max()), float(p.speed.min())
    lead = {n: request_lead * float(header["speedup"]) * vmax[n] / vmin[n] for n in motions}
    return worst_case_waiting(zones, motions, braking=brk, request_leads=lead)


def check_waiting(log: Path, request_lead: float,
                  exclude: tuple[float, float] | None = None) -> dict[str, float]:
    """Longest time at rest in one lap per robot; asserts it is within the bound.

    Laps that overlap ``exclude`` (simulated s: a robot dead inside a zone blocks it by
    design) or an agent restart are skipped.
    """
    recs = read(log)
    header = recs[0]
    bound = lost_bounds(header, request_lead)
    sc = load_scenario(header["scenario"])
    lengths = {r.name: float(r.path.length) for r in sc.robots}
    out = {}
    for name, sm in samples(recs).items():
        L = lengths[name]
        s0 = sm[0][3]
        per_lap: dict[int, float] = defaultdict(float)
        spoiled: set[int] = set()
        for (t1, _, _, s1, i1), (t2, _, _, s2, i2) in itertools.pairwise(sm):
            k = math.floor((s1 - s0) / L)
            if i1 != i2 or (exclude is not None and t2 > exclude[0] and t1 < exclude[1]):
                spoiled.add(k)
            if s2 == s1 and t2 - t1 < 1.0:  # standing still (gaps are lost batches)
                per_lap[k] += t2 - t1
        kept = [v for k, v in per_lap.items() if k not in spoiled]
        out[name] = max(kept, default=0.0)
        assert out[name] <= bound[name], (name, out[name], bound[name])
    return out
