"""Benchmark: exact disk coverage arcs for 100,000 points × 4 robots on 2,000-vertex loops.

Run:  .venv/bin/python benchmarks/bench_coverage.py [--points 100000] [--robots 4]

Each robot travels a random smooth loop over a 100 m × 100 m field (a star-shaped curve
``r(θ) = r_0 (1 + Σ small harmonics)`` sampled at 2,000 vertices), footprint radius 2 m, points
uniform. ``disk_coverage`` is timed for all robots together (best of 3, after a warm-up),
including one build of the points' grid per run (robots share it, as in a scenario).

``disk_coverage`` runs its compiled kernel (numba, the ``fast`` extra) at this size; the
numpy path (grid candidates, flat pair arrays) is timed beside it, and the two must give
the same arcs bit for bit.

Baseline, in the same run: the naive exact method that solves the segment–disk quadratic for
every (point, segment) pair (numpy, in chunks of points) and merges per point; it is timed on a
subsample of the points and its time scaled linearly to the full set (its cost is exactly
proportional to points × segments). The baseline's arcs are checked against ``disk_coverage``
on the subsample.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from _machine import machine

from persimon.geometry import ClosedPath, CoverageArcs, _candidates, _coverage, disk_coverage


def random_loop(rng: np.random.Generator, m: int) -> ClosedPath:
    theta = 2 * np.pi * np.arange(m) / m
    r = np.ones(m)
    for k in range(2, 7):
        r += rng.uniform(-0.08, 0.08) * np.cos(k * theta + rng.uniform(0, 2 * np.pi))
    r0 = rng.uniform(20, 40)
    c = rng.uniform(40, 60, size=2)
    xy = c + (r0 * r)[:, None] * np.column_stack((np.cos(theta), np.sin(theta)))
    return ClosedPath.polyline(xy)


def naive_covered_length(path: ClosedPath, rho: float, q: np.ndarray) -> np.ndarray:
    """All points × all segments: per pair the clipped quadratic; lengths summed per point.

    Pieces of one point on different segments never overlap except at shared vertices (a disk
    meets a segment in one interval), so the covered length is the plain sum.
    """
    P0 = path.vertices
    d = np.roll(P0, -1, axis=0) - P0
    ell = np.hypot(d[:, 0], d[:, 1])
    out = np.zeros(q.shape[0])
    for lo in range(0, q.shape[0], 500):
        w = q[lo : lo + 500, None, :] - P0[None, :, :]
        along = (w[..., 0] * d[:, 0] + w[..., 1] * d[:, 1]) / ell
        h = np.abs(w[..., 0] * d[:, 1] - w[..., 1] * d[:, 0]) / ell
        half = np.sqrt(np.maximum(rho * rho - h * h, 0.0))
        a = np.clip(along - half, 0.0, ell)
        b = np.clip(along + half, 0.0, ell)
        out[lo : lo + 500] = np.sum(b - a, axis=1)
    return out


def best_of(fn, repeat: int = 3) -> float:  # type: ignore[no-untyped-def]
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--vertices", type=int, default=2_000)
    ap.add_argument("--radius", type=float, default=2.0)
    ap.add_argument("--subsample", type=int, default=2_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = ap.parse_args()

    rng = np.random.default_rng(args.seed)
    paths = [random_loop(rng, args.vertices) for _ in range(args.robots)]
    q = rng.uniform(0, 100, size=(args.points, 2))
    rho = args.radius

    results: list[CoverageArcs] = []

    def run_all() -> None:
        # As in Scenario.coverage(): the point grid is built once (first robot) and shared
        # through disk_coverage's content-keyed cache; clear it so every run pays for it.
        _candidates._GRID_CACHE.clear()
        results.clear()
        results.extend(disk_coverage(p, rho, q) for p in paths)

    t_fast = best_of(run_all)
    fast = list(results)
    switch = _coverage.COMPILED_MIN_POINTS
    _coverage.COMPILED_MIN_POINTS = 10**18  # the numpy path
    t_numpy = best_of(run_all)
    _coverage.COMPILED_MIN_POINTS = switch
    for a, b in zip(fast, results, strict=True):
        assert np.array_equal(a.indptr, b.indptr)
        assert np.array_equal(a.start, b.start)
        assert np.array_equal(a.end, b.end)
    compiled = _coverage._compiled(args.points)
    n_arcs = sum(r.n_arcs for r in results)
    covered = sum(np.count_nonzero(r.counts()) for r in results)

    sub = q[: args.subsample]
    t_naive_sub = best_of(lambda: [naive_covered_length(p, rho, sub) for p in paths], repeat=1)
    t_naive = t_naive_sub * args.points / sub.shape[0]

    err = max(
        float(
            np.max(np.abs(naive_covered_length(p, rho, sub) - r.covered_length()[: sub.shape[0]]))
        )
        for p, r in zip(paths, results, strict=True)
    )

    print(
        f"disk_coverage: {args.points} points x {args.robots} robots x {args.vertices} vertices, "
        f"radius {rho} m"
    )
    print(f"  arcs: {n_arcs} (point-robot pairs covered: {covered})")
    which = "compiled kernel" if compiled else "numpy path (numba not installed)"
    print(f"  disk_coverage, all robots (best of 3): {t_fast:.3f} s ({which})")
    print(f"  numpy path (grid candidates, pair arrays), same arcs bit for bit: {t_numpy:.3f} s "
          f"-> {t_numpy / t_fast:.1f}x; load average {os.getloadavg()[0]:.1f}")
    print(
        f"  naive all-pairs quadratic: {t_naive_sub:.3f} s on {sub.shape[0]} points, "
        f"scaled to {args.points}: {t_naive:.1f} s"
    )
    print(f"  speed-up vs naive: {t_naive / t_fast:.0f}x")
    print(f"  max |covered length difference| vs naive on the subsample: {err:.2e} m")
    if args.json:
        m = machine()
        doc = {"benchmark": "coverage", "machine": m, "date": m["date"],
               "points": args.points, "robots": args.robots, "vertices": args.vertices,
               "radius": rho, "arcs": n_arcs, "fast_s": t_fast, "compiled": compiled,
               "numpy_s": t_numpy, "candidates": "grid", "naive_s": t_naive,
               "naive_subsample": sub.shape[0],
               "max_error_m": err}
        with open(args.json, "w") as f:
            json.dump(doc, f, indent=1)


if __name__ == "__main__":
    main()
