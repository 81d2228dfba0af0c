"""The aligned-basis minmax LP: today's dense window rows against prefix-time rows, one run.

One robot on a circle of ``bench_solve.py``'s instance (disk footprint, hot spots in ``p``),
on the ``aligned`` basis. Both formulations get the same basis and counted points and solve
the first stage (the optimal peak ``Z̄*``):

* dense: window and stability rows over the slowness ``α`` (one entry per cell under a
  stretch) into ``_minmax.solve_minmax_lp``;
* prefix: one cumulative-time variable per breakpoint, ``O(arcs)`` entries per row
  (``_prefix_minmax.prefix_minmax_optimum``).

The two optima must agree to 1e-9 (relative); the prefix one is re-checked by the exact
steady-state peak of its rendered profile. Timings include building the rows (``Φ`` for the
dense LP).

    .venv/bin/python benchmarks/bench_minmax_aligned.py --sizes 1000 4000 10000
    .venv/bin/python benchmarks/bench_minmax_aligned.py \
        --json benchmarks/results/minmax_aligned.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time

import numpy as np
from _machine import machine
from bench_solve import make_instance, persimon_problem

from persimon.controllers import build_basis
from persimon.controllers._minmax import solve_minmax_lp
from persimon.controllers._objective import Options
from persimon.controllers._prefix_minmax import prefix_minmax_optimum
from persimon.controllers._verify import counted_points, steady_state_peak


def run(n_points: int, dense: bool) -> dict:
    paths, xy, p = make_instance(n_points, 1)
    pb = persimon_problem(paths, xy, p, count=1)
    pb = dataclasses.replace(pb, robots=(dataclasses.replace(pb.robots[0], basis="aligned"),))
    r = pb.robots[0]
    basis = build_basis(r)
    counted = counted_points(pb)
    out: dict = {"n": n_points, "cells": basis.size}
    t0, c0 = time.perf_counter(), time.process_time()
    new = prefix_minmax_optimum(pb, [basis], counted, Options())
    out["prefix_s"], out["prefix_cpu_s"] = time.perf_counter() - t0, time.process_time() - c0
    out["prefix_peak"] = new.value
    out["prefix_rows"] = new.stats["rows_used"]
    out["prefix_rounds"] = new.stats["rounds"]
    prof = basis.render(new.coefficients[0])
    out["prefix_recomputed"] = float(np.max(steady_state_peak(r.arcs, r.consumption,
                                                              pb.production, prof)))
    if dense:
        t0, c0 = time.perf_counter(), time.process_time()
        phi = basis.phi(r.arcs)
        old = solve_minmax_lp(r, basis, phi, pb.production, counted, 0.0)
        out["dense_s"], out["dense_cpu_s"] = time.perf_counter() - t0, time.process_time() - c0
        out["dense_peak"] = old.peak
        out["ratio"] = out["dense_s"] / out["prefix_s"]
        out["ratio_cpu"] = out["dense_cpu_s"] / out["prefix_cpu_s"]
        out["agreement"] = abs(old.peak - new.value) / abs(old.peak)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 4000, 10_000])
    ap.add_argument("--dense-max", type=int, default=10_000, help="largest N for the dense LP")
    ap.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = ap.parse_args()
    results = []
    for n in args.sizes:
        r = run(n, n <= args.dense_max)
        results.append(r)
        line = (f"{n:>8,} points x 1 robot, {r['cells']:,} aligned cells: prefix LP "
                f"{r['prefix_s']:7.2f} s wall {r['prefix_cpu_s']:7.2f} s CPU (Z* "
                f"{r['prefix_peak']:.10g}, exact peak {r['prefix_recomputed']:.10g}, "
                f"{r['prefix_rows']} rows, {r['prefix_rounds']} rounds)")
        if "dense_s" in r:
            line += (f"\n{'':>8}  dense LP  {r['dense_s']:7.2f} s wall {r['dense_cpu_s']:7.2f} s "
                     f"CPU (Z* {r['dense_peak']:.10g}) -> {r['ratio']:.1f}x wall, "
                     f"{r['ratio_cpu']:.1f}x CPU, relative |ΔZ*| = {r['agreement']:.2g}")
            assert r["agreement"] <= 1e-9, r
        print(line + f"; load {os.getloadavg()[0]:.1f}", flush=True)
    if args.json:
        m = machine()
        with open(args.json, "w") as f:
            json.dump({"benchmark": "minmax_aligned", "machine": m, "date": m["date"],
                       "results": results}, f, indent=1)


if __name__ == "__main__":
    main()
