"""Benchmark: planned paths (``persimon plan-paths``) against two paths a user would draw.

Run:  .venv/bin/python benchmarks/bench_plan.py [--maps hotspots,corridors,lroom] [--improve 0]

Three generated maps (points on a 0.4 m grid):

* ``hotspots``: a 10 m x 8 m room with three production hot spots, 3 robots;
* ``corridors``: three 16 m x 1.6 m corridors joined by a 1.6 m wide hall at one end, 3 robots;
* ``lroom``: an L-shaped 10 m x 10 m room (the top-right 6 m x 6 m missing), 2 robots.

For each map, side by side in the same run and on the same points and robots:

* ``hull``: the points split by plain k-means, one loop per robot along the convex hull of its
  part, inset by the footprint radius (so the footprint reaches the hull);
* ``lawnmower``: the region split into equal-width strips, one boustrophedon per strip with
  lanes 1.8 ρ apart (footprints just overlap);
* ``loop`` and ``lanes``: ``persimon.planning.plan_paths`` with each style.

For each: the points left uncovered, the stability margin of the margin-optimal controllers
(``persimon.controllers.solve``; negative means some point's field grows without bound), and
the peak field of an exact simulation from a zero field over the same duration for every
method (600 s), under those controllers.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from persimon.planning import balanced_partition, lanes_tour, plan_paths, uncovered_points

ROBOT = {
    "footprint": {"radius": 0.8},
    "consumption": 2.0,
    "speed": {"min": 0.05, "max": 1.0},
    "basis": {"kind": "rectangular", "count": 60},
}


def _grid(x0: float, y0: float, x1: float, y1: float, h: float = 0.4) -> np.ndarray:
    xs, ys = np.meshgrid(np.arange(x0 + h / 2, x1, h), np.arange(y0 + h / 2, y1, h))
    return np.column_stack([xs.ravel(), ys.ravel()])


def _bumps(xy: np.ndarray, base: float, spots: list[tuple[float, float, float, float]]
           ) -> np.ndarray:
    p = np.full(xy.shape[0], base)
    for cx, cy, s, a in spots:
        p += a * np.exp(-((xy[:, 0] - cx) ** 2 + (xy[:, 1] - cy) ** 2) / (2 * s * s))
    return p


def maps() -> dict[str, tuple[np.ndarray, np.ndarray, int]]:
    """name -> (points (N, 2), production (N,), robots)."""
    out = {}
    xy = _grid(0, 0, 10, 8)
    out["hotspots"] = (
        xy, _bumps(xy, 0.01, [(2, 6, 0.7, 0.12), (8, 2, 0.7, 0.12), (7, 6.5, 0.5, 0.08)]), 3
    )
    parts = [_grid(0, 0, 16, 1.6), _grid(0, 3.2, 16, 4.8), _grid(0, 6.4, 16, 8.0),
             _grid(16, 0, 17.6, 8.0)]
    xy = np.vstack(parts)
    out["corridors"] = (xy, _bumps(xy, 0.01, [(4, 4, 1.0, 0.06), (12, 0.8, 1.0, 0.06)]), 3)
    xy = _grid(0, 0, 10, 10)
    xy = xy[~((xy[:, 0] > 4) & (xy[:, 1] > 4))]
    out["lroom"] = (xy, _bumps(xy, 0.01, [(2, 8, 0.8, 0.1), (8, 2, 0.8, 0.1)]), 2)
    return out


def _doc(xy: np.ndarray, p: np.ndarray, paths: list[np.ndarray] | None, n: int
         ) -> dict[str, Any]:
    robots = []
    for k in range(n):
        r: dict[str, Any] = {**ROBOT, "name": f"r{k}"}
        if paths is not None:
            r["path"] = {"waypoints": paths[k].tolist()}
        robots.append(r)
    return {"points": {"xy": xy.tolist(), "production": p.tolist()}, "robots": robots}


def _hull_paths(xy: np.ndarray, n: int, rho: float) -> list[np.ndarray]:
    from scipy.spatial import ConvexHull

    # Plain k-means regions with as many points each (what a user would sketch).
    part = balanced_partition(xy, np.ones(xy.shape[0]), np.full(n, 1.0 / n))
    out = []
    for k in range(n):
        mine = xy[part == k]
        h = mine[ConvexHull(mine).vertices]
        c = mine.mean(axis=0)
        d = np.linalg.norm(h - c, axis=1, keepdims=True)
        out.append(c + (h - c) * np.clip((d - rho) / d, 0.2, None))
    return out


def _lawnmower_paths(xy: np.ndarray, n: int, rho: float) -> list[np.ndarray]:
    x0, x1 = float(xy[:, 0].min()), float(xy[:, 0].max())
    edges = np.linspace(x0, x1 + 1e-9, n + 1)
    out = []
    for k in range(n):
        mine = xy[(xy[:, 0] >= edges[k]) & (xy[:, 0] < edges[k + 1])]
        out.append(lanes_tour(mine, 1.8 * rho))
    return out


def evaluate(doc: dict[str, Any], duration: float) -> tuple[int, float, float, float]:
    """(uncovered points, margin, peak field over the run, seconds)."""
    from persimon.controllers import solve
    from persimon.scenario import scenario_from_dict
    from persimon.sim import simulate

    t = time.perf_counter()
    sc = scenario_from_dict(doc)
    miss = int(uncovered_points(sc).size)
    sol = solve(sc)
    sim = simulate(sc, sol, duration, samples=300)
    return miss, float(sol.stability_margin), float(sim.peak_field), time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="hotspots,corridors,lroom")
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--improve", type=int, default=0)
    args = ap.parse_args()
    rho = float(ROBOT["footprint"]["radius"])  # type: ignore[index]
    print(f"{'map':10} {'method':10} {'uncovered':>9} {'margin':>10} {'peak':>9} {'s':>6}")
    for name in args.maps.split(","):
        xy, p, n = maps()[name]
        rows = []
        for method in ("hull", "lawnmower", "loop", "lanes"):
            t0 = time.perf_counter()
            if method == "hull":
                doc = _doc(xy, p, _hull_paths(xy, n, rho), n)
            elif method == "lawnmower":
                doc = _doc(xy, p, _lawnmower_paths(xy, n, rho), n)
            else:
                doc = plan_paths(_doc(xy, p, None, n), n, style=method,
                                 improve=args.improve).document
            plan_s = time.perf_counter() - t0
            miss, margin, peak, s = evaluate(doc, args.duration)
            rows.append((method, miss, margin, peak))
            print(f"{name:10} {method:10} {miss:9d} {margin:10.4g} {peak:9.4g} "
                  f"{plan_s + s:6.1f}", flush=True)
        best_base = max(r[2] for r in rows[:2])
        best_plan = max(r[2] for r in rows[2:])
        print(f"{name:10} best planned margin {best_plan:.4g} vs best baseline {best_base:.4g}")


if __name__ == "__main__":
    main()
