"""Synchronised plans vs the independent ones, side by side in the same run (issue 13).

For n = 2..6 circles through one common point (one shared zone) and for the issue's motivating
case (four figure-eights sharing one zone), every plan is run by the stop-and-go supervisor and
the exact simulator for ``PERIODS`` of its longest period from the start positions it was made
for; the table gives the simulated peak, the stops, the planning time, and for the
synchronised plan the LP iterations and the time per iteration.

    .venv/bin/python benchmarks/bench_sync.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

from persimon.controllers._sync_compare import compare_schedules
from persimon.scenario import scenario_from_dict

PERIODS = 20.0


def _robot(name: str, path: dict[str, Any], vmin: float, vmax: float) -> dict[str, Any]:
    return {"name": name, "path": path, "footprint": {"radius": 0.6}, "consumption": 2.0,
            "speed": {"min": vmin, "max": vmax}, "basis": {"kind": "rectangular", "count": 24},
            "body_radius": 0.2}


def circles_through_one_point(n: int) -> Any:
    """n circles of radius 3 m through the origin, centres 3 m away at 2πk/n."""
    robots, xy = [], []
    for k in range(n):
        ang = 2 * math.pi * k / n
        c = [3.0 * math.cos(ang), 3.0 * math.sin(ang)]
        robots.append(_robot(f"r{k}", {"circle": {"center": c, "radius": 3.0},
                                       "tolerance": 0.01}, 0.1, 1.0 - 0.05 * k))
        xy.append([6.0 * math.cos(ang), 6.0 * math.sin(ang)])
        xy.append([3.0 * (math.cos(ang) - math.sin(ang)), 3.0 * (math.sin(ang) + math.cos(ang))])
    return scenario_from_dict({"points": {"xy": xy, "production": 0.05}, "robots": robots})


def four_eights(vmin: float = 0.05) -> Any:
    """Four figure-eights (Gerono, a = 3, b = 1.5) on a cross at ±2.2 m: one zone, 66–68 %
    of each loop (the issue's case: 63 %)."""
    robots = []
    for k, (dx, dy) in enumerate([(-2.2, 0.0), (2.2, 0.0), (0.0, -2.2), (0.0, 2.2)]):
        w = [[3.0 * math.sin(2 * math.pi * i / 64) + dx,
              1.5 * math.sin(4 * math.pi * i / 64) + dy] for i in range(64)]
        robots.append(_robot(f"e{k}", {"waypoints": w}, vmin, 1.0))
    grid = [[x * 0.5, y * 0.5] for x in range(-12, 13) for y in range(-10, 11)]
    sc = scenario_from_dict({"points": {"xy": grid, "production": 0.05}, "robots": robots})
    # Keep the points footprints cover for >= 0.5 m of path in all (the fringe of a footprint
    # cannot be kept bounded at this production).
    cov = sc.coverage()
    hit = [sum(float(a.end[k] - a.start[k]) for a in cov
               for k in range(int(a.indptr[i]), int(a.indptr[i + 1]))) >= 0.5
           for i in range(len(grid))]
    xy = [p for p, h in zip(grid, hit, strict=True) if h]
    return scenario_from_dict({"points": {"xy": xy, "production": 0.02}, "robots": robots})


def _row(name: str, out: dict[str, Any], sync_stats: dict[str, Any]) -> str:
    s, m, a, c = (out[k] for k in ("synchronised", "margin", "avoid", "constant"))
    it = max(int(sync_stats.get("iterations", 0)), 1)
    lp_s = sum(h.get("seconds", 0.0) for h in sync_stats.get("history", []))
    return (f"| {name} | {s.peak:.4g} ({s.stops}) | {out['synchronised_predicted'].peak:.4g} | "
            f"{m.peak:.4g} ({m.stops}) | {a.peak:.4g} ({a.stops}) | {c.peak:.4g} ({c.stops}) | "
            f"{s.seconds_to_plan:.2f} | {m.seconds_to_plan:.2f} | {a.seconds_to_plan:.2f} | "
            f"{sync_stats.get('iterations', 0)} | {1e3 * lp_s / it:.1f} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="2 and 3 robots only")
    args = ap.parse_args()

    print("| layout | synchronised peak (stops) | predicted | independent margin (stops) | "
          "--avoid-collisions (stops) | constant v_max (stops) | plan s (sync) | "
          "plan s (margin) | plan s (avoid) | LP iterations | ms / iteration |")
    print("|" + "---|" * 11)
    cases = [(f"{n} circles, one point", circles_through_one_point(n))
             for n in ((2, 3) if args.quick else range(2, 7))]
    if not args.quick:
        cases.append(("four figure-eights, one zone", four_eights()))
    for name, sc in cases:
        t = time.perf_counter()
        out = compare_schedules(sc, periods=PERIODS)
        took = time.perf_counter() - t
        print(_row(name, out, out["synchronised"].stats), f"<!-- {took:.1f} s -->", flush=True)


if __name__ == "__main__":
    main()
