"""Robustness of a margin-optimal controller to a uniform production error (theory §2).

The stability margin ``B = min_q (Σ_r c_r τ_r / T_r - p)`` is the largest uniform additive
error in the production that the controller tolerates. This script solves the margin LP
for a two-robot scenario, then simulates the field exactly with the true production
``p + e`` for ``e = 0.9 B`` (just below the margin: the field stays bounded) and
``e = 1.1 B`` (just above: it grows, at the binding point by about ``(e - B)`` per second),
from a zero initial field over many laps, and prints the figures.

Usage::

    .venv/bin/python scripts/robustness_study.py [--laps 300]
"""

from __future__ import annotations

import argparse

import numpy as np

from persimon.controllers import solve
from persimon.scenario import scenario_from_dict
from persimon.sim import simulate


def scenario():  # type: ignore[no-untyped-def]
    # Points on a 7 x 3 grid around two crossing loops; one robot each.
    xs, ys = np.meshgrid(np.linspace(0.0, 4.0, 7), np.linspace(-0.5, 0.5, 3))
    xy = [*np.c_[xs.ravel(), ys.ravel()].tolist(), [2.0, 1.5], [2.0, -1.5]]
    return scenario_from_dict({
        "points": {"xy": xy, "production": 0.1},
        "robots": [
            {"name": "r1", "path": {"waypoints": [[-1, -0.5], [5, -0.5], [5, 0.5], [-1, 0.5]]},
             "footprint": {"radius": 0.8}, "consumption": 2.0,
             "speed": {"min": 0.1, "max": 1.0}, "basis": {"kind": "aligned"}},
            {"name": "r2", "path": {"waypoints": [[2, -2.2], [3.2, 0], [2, 2.2], [0.8, 0]]},
             "footprint": {"radius": 0.8}, "consumption": 1.5,
             "speed": {"min": 0.2, "max": 0.8}, "basis": {"kind": "aligned"}, "start": 1.0},
        ],
    })


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--laps", type=int, default=300, help="laps of the slowest robot")
    args = ap.parse_args()
    sc = scenario()
    sol = solve(sc, "margin")
    B = float(sol.stability_margin)
    periods = [r.profile.period for r in sol.robots]
    T = max(periods)
    duration = args.laps * T
    p = np.asarray(sc.points.production)
    binding = np.asarray(sol.binding, dtype=int)
    print(f"margin LP: status {sol.status.value}, stability margin B = {B:.6f} field units/s, "
          f"periods {[round(x, 3) for x in periods]} s, binding points {binding.tolist()}")
    lap_ends = np.arange(0, args.laps + 1) * T
    print(f"simulating {args.laps} laps ({duration:.0f} s) from a zero field")
    for f in (0.9, 1.1):
        e = f * B
        res = simulate(sc, sol, duration, true_production=p + e, snapshot_times=lap_ends)
        snaps = np.asarray(res.snapshots)  # (laps + 1, N)
        # max over points within each lap, from the exact samples
        lap_of = np.minimum((np.asarray(res.times) // T).astype(int), args.laps - 1)
        per_lap = np.zeros(args.laps)
        np.maximum.at(per_lap, lap_of, np.asarray(res.max_field))
        q = int(binding[0]) if binding.size else int(np.argmax(res.final_field))
        half = args.laps // 2
        slope = (snaps[-1, q] - snaps[half, q]) / (lap_ends[-1] - lap_ends[half])
        growth = (per_lap[-1] - per_lap[half]) / (args.laps - half)
        verdict = "bounded" if f < 1 else "grows"
        print(f"\ne = {f:.1f} B = {e:.6f}: peak field {res.peak_field:.4f}, final max "
              f"{float(np.max(res.final_field)):.4f} ({verdict})")
        print(f"  lap   max field in lap   field at binding point q={q} at lap end")
        for k in (1, 2, 5, 10, 20, 50, 100, 200, args.laps):
            if k <= args.laps:
                print(f"  {k:4d}   {per_lap[k - 1]:15.4f}   {snaps[k, q]:15.4f}")
        print(f"  growth of the per-lap peak over the second half: {growth:+.5f} per lap "
              f"({growth / T:+.6f} /s)")
        print(f"  binding-point slope over the second half: {slope:+.6f} /s "
              f"(predicted max(0, e - B) = {max(0.0, e - B):+.6f} /s)")


if __name__ == "__main__":
    main()
