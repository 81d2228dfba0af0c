"""Policy study: the collision-avoidance policies side by side on crossing layouts.

For each layout (two crossing loops, three loops through one point, a figure-eight against a
circle) and each supervisor policy, the margin-optimal controllers (``persimon.controllers
.solve``) run under the stop-and-go supervisor for ``--duration`` seconds; the table shows

* stop time per lap: measured mean and maximum over robots and laps, and the computed worst
  case ``Δ`` (largest over robots),
* margin: nominal ``B``, guaranteed ``B_guar`` with worst-case waiting, and the margin lost,
* peak field of the exact simulation with the stops (from a zero initial field),
* minimum centre separation reached over the run against the clearance.

The last rows per layout plan with the waiting added to the periods (``avoidance_plan``).

Run::

    .venv/bin/python scripts/policy_study.py [--duration 3000] [--json out.json] [--markdown]

``--markdown`` prints the table of ``docs/avoidance.md`` §6 (regenerate it with
``--duration 2000 --markdown``); rows the two policies agree on are printed once.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np

from persimon.avoidance import (
    Supervisor,
    avoidance_plan,
    find_zones,
    guaranteed_margin,
    margin_with_waiting,
    supervise,
)
from persimon.controllers import solve
from persimon.scenario import Scenario, scenario_from_dict
from persimon.sim import simulate


def _robot(name: str, path: dict[str, Any], *, vmax: float = 1.0, start: float = 0.0
           ) -> dict[str, Any]:
    return {"name": name, "path": path, "footprint": {"radius": 0.6}, "consumption": 2.0,
            "speed": {"min": 0.2, "max": vmax}, "basis": {"kind": "rectangular", "count": 12},
            "start": start, "body_radius": 0.2}


def _points(paths: list[Any], spacing: float = 0.5) -> list[list[float]]:
    """A grid around the paths, kept where some footprint reaches (so the LP is feasible)."""
    from persimon.geometry import ClosedPath

    cps = []
    for p in paths:
        if "circle" in p:
            c = p["circle"]
            cps.append(ClosedPath.circle(c["center"], c["radius"], tolerance=0.01))
        else:
            cps.append(ClosedPath.polyline(p["waypoints"]))
    allv = np.vstack([cp.vertices for cp in cps])
    lo, hi = allv.min(axis=0) - 0.5, allv.max(axis=0) + 0.5
    xs = np.arange(lo[0], hi[0], spacing)
    ys = np.arange(lo[1], hi[1], spacing)
    grid = np.array([[x, y] for x in xs for y in ys])
    near = np.zeros(len(grid), bool)
    for cp in cps:
        s = np.linspace(0, cp.length, int(cp.length / 0.05), endpoint=False)
        pts = cp.point_at(s)
        d = np.min(np.hypot(grid[:, None, 0] - pts[None, :, 0],
                            grid[:, None, 1] - pts[None, :, 1]), axis=1)
        near |= d < 0.5
    return grid[near].tolist()


def layouts() -> dict[str, Scenario]:
    out = {}
    paths = [{"circle": {"center": [0.0, 0.0], "radius": 2.0}, "tolerance": 0.01},
             {"circle": {"center": [2.5, 0.0], "radius": 2.0}, "tolerance": 0.01}]
    robots = [_robot("a", paths[0]), _robot("b", paths[1], vmax=0.8, start=1.0)]
    out["two crossing loops"] = scenario_from_dict(
        {"points": {"xy": _points(paths), "production": 0.05}, "robots": robots})

    paths, robots = [], []
    for i, name in enumerate(("a", "b", "c")):
        ang = 2 * math.pi * i / 3
        p = {"circle": {"center": [3 * math.cos(ang), 3 * math.sin(ang)], "radius": 3.0},
             "tolerance": 0.01}
        paths.append(p)
        robots.append(_robot(name, p, vmax=1.0 - 0.1 * i, start=3.0 * i))
    out["three loops, one point"] = scenario_from_dict(
        {"points": {"xy": _points(paths), "production": 0.05}, "robots": robots})

    n = 64
    eight = {"waypoints": [[3 * math.sin(2 * math.pi * k / n), 1.5 * math.sin(4 * math.pi * k / n)]
                           for k in range(n)]}
    circ = {"circle": {"center": [0.0, 0.0], "radius": 1.6}, "tolerance": 0.01}
    robots = [_robot("eight", eight, start=0.5), _robot("circle", circ, vmax=0.7)]
    out["figure-eight vs circle"] = scenario_from_dict(
        {"points": {"xy": _points([eight, circ]), "production": 0.05}, "robots": robots})
    return out


def study_row(sc: Scenario, profiles: dict[str, Any], policy: str, duration: float,
              zones: Any) -> dict[str, Any]:
    run = supervise(sc, profiles, duration, policy=policy, zones=zones)
    guar, waiting = guaranteed_margin(sc, profiles, policy, zones=zones)
    nominal = margin_with_waiting(sc, profiles, {})
    per_lap = np.concatenate([
        run.stop_time_per_lap(r.name, r.start, r.path.length)[:max(1, run.laps_completed[r.name])]
        for r in sc.robots
    ])
    res = simulate(sc, run.trajectories, duration)
    clearance = min(a.body_radius + b.body_radius + sc.avoidance.safety_distance
                    for i, a in enumerate(sc.robots) for b in sc.robots[i + 1:])
    sep = min(d for m in run.min_distance.values() for d in m.values())
    return {
        "policy": policy,
        "stop_per_lap_mean": float(per_lap.mean()),
        "stop_per_lap_max": float(per_lap.max()),
        "worst_case_per_lap": float(max(waiting.values())),
        "margin_nominal": nominal,
        "margin_guaranteed": guar,
        "margin_lost": nominal - guar,
        "peak_field": float(res.peak_field),
        "min_separation": sep,
        "clearance": clearance,
        "laps_min": min(run.laps_completed.values()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=3000.0, help="seconds per run")
    ap.add_argument("--json", default=None, help="also write the rows as JSON here")
    ap.add_argument("--markdown", action="store_true",
                    help="also print the table of docs/avoidance.md section 6")
    args = ap.parse_args()

    from rich.console import Console
    from rich.table import Table

    console = Console(width=180)
    rows = []
    for name, sc in layouts().items():
        t0 = time.perf_counter()
        zones = find_zones(sc)
        profiles = {r.name: r.profile for r in solve(sc).robots}
        table = Table(title=f"{name}: {len(zones)} zones, {len(sc.robots)} robots, "
                            f"{args.duration:g} s")
        for col in ("controller", "policy", "stop/lap mean s", "stop/lap max s",
                    "worst Δ s", "B nominal", "B guar.", "B lost", "peak field",
                    "min sep m", "clearance m", "min laps"):
            table.add_column(col, justify="left" if col in ("controller", "policy") else "right")
        for label, profs in (("margin-optimal", profiles), ("planned w/ waiting", None)):
            for policy in Supervisor.policies:
                if profs is None:
                    plan = avoidance_plan(sc, policy=policy, zones=zones)
                    use = plan.profiles
                else:
                    use = profs
                row = study_row(sc, use, policy, args.duration, zones)
                row.update(layout=name, controller=label)
                rows.append(row)
                table.add_row(
                    label, policy, f"{row['stop_per_lap_mean']:.3f}",
                    f"{row['stop_per_lap_max']:.3f}", f"{row['worst_case_per_lap']:.3f}",
                    f"{row['margin_nominal']:.4f}", f"{row['margin_guaranteed']:.4f}",
                    f"{row['margin_lost']:.4f}", f"{row['peak_field']:.3f}",
                    f"{row['min_separation']:.3f}", f"{row['clearance']:.3f}",
                    str(row["laps_min"]),
                )
        console.print(table)
        console.print(f"  ({time.perf_counter() - t0:.1f} s)")
    if args.json:
        from persimon._io import write_json

        write_json(args.json, rows)
    if args.markdown:
        print(markdown(rows))


_FIGURES = ("stop_per_lap_mean", "stop_per_lap_max", "worst_case_per_lap", "margin_nominal",
            "margin_guaranteed", "peak_field", "min_separation")


def markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as the markdown table of docs/avoidance.md section 6."""
    out = ["| layout | controllers | policy | stop/lap mean | max | worst case Δ | B nominal "
           "| B guaranteed | peak field | min sep / clearance |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    label = {"margin-optimal": "margin-optimal", "planned w/ waiting": "planned"}
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["layout"], r["controller"]), []).append(r)
    for (layout, controller), rs in groups.items():
        same = all(all(math.isclose(r[k], rs[0][k], rel_tol=1e-9, abs_tol=1e-12)
                       for k in _FIGURES) for r in rs)
        for r in rs[:1] if same else rs:
            out.append(
                f"| {layout} | {label[controller]} | {'all' if same else r['policy']} "
                f"| {r['stop_per_lap_mean']:.3g} s | {r['stop_per_lap_max']:.3g} s "
                f"| {r['worst_case_per_lap']:.3g} s | {r['margin_nominal']:.3g} "
                f"| {r['margin_guaranteed']:.3g} | {r['peak_field']:.3g} "
                f"| {r['min_separation']:.3f} / {r['clearance']:.3g} m |")
    return "\n".join(out)


if __name__ == "__main__":
    main()
