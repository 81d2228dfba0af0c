"""The aligned-basis margin LP: today's Φ rows against prefix-time rows, in one run.

Same instance as ``bench_solve.py`` (robots on overlapping circles, disk footprints, hot spots
in ``p``), every robot on the ``aligned`` basis (optimal over all position-only controllers).
Both formulations get the same bases and counted points:

* classic: ``Φ`` rows (one entry per aligned cell under each arc) into
  ``_margin.solve_margin_lp``;
* prefix: one cumulative-time variable per breakpoint, ``O(arcs)`` entries per row, into
  ``_prefix.solve_prefix_margin_lp``.

Both optima are re-checked by ``stability_margin`` (the public recomputation from the rendered
profiles) and must agree to 1e-9. The classic LP is skipped above ``--classic-max`` points.

    .venv/bin/python benchmarks/bench_solve_aligned.py                   # 1k, 4k, 10k, 100k
    .venv/bin/python benchmarks/bench_solve_aligned.py --sizes 1000 4000 --json out.json
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from _machine import machine
from bench_solve import make_instance, persimon_problem

from persimon.controllers import build_basis, stability_margin
from persimon.controllers._margin import solve_margin_lp
from persimon.controllers._objective_margin import point_rows
from persimon.controllers._prefix import solve_prefix_margin_lp
from persimon.controllers._verify import counted_points


def aligned_problem(n_points: int, n_robots: int):  # type: ignore[no-untyped-def]
    paths, xy, p = make_instance(n_points, n_robots)
    pb = persimon_problem(paths, xy, p, count=1)
    import dataclasses

    return dataclasses.replace(
        pb, robots=tuple(dataclasses.replace(r, basis="aligned") for r in pb.robots)
    )


def run(n_points: int, n_robots: int, classic: bool) -> dict:
    pb = aligned_problem(n_points, n_robots)
    bases = [build_basis(r) for r in pb.robots]
    idx = np.flatnonzero(counted_points(pb))
    out: dict = {"n": n_points, "robots": n_robots, "cells": [b.size for b in bases]}
    t0 = time.perf_counter()
    new = solve_prefix_margin_lp(pb, idx, bases)
    out["prefix_s"] = time.perf_counter() - t0
    out["prefix_margin"] = new.margin
    out["prefix_rows"] = new.rows_used
    out["prefix_rounds"] = new.rounds
    prof = [b.render(a) for b, a in zip(bases, new.coefficients, strict=True)]
    out["prefix_recomputed"] = stability_margin(pb, prof)
    if classic:
        t0 = time.perf_counter()
        G = point_rows(pb, [b.phi(r.arcs) for b, r in zip(bases, pb.robots, strict=True)], idx)
        out["classic_build_s"] = time.perf_counter() - t0
        out["classic_nnz_per_row"] = G.nnz / G.shape[0]
        t0 = time.perf_counter()
        old = solve_margin_lp(G, pb.production[idx], bases, waiting=np.asarray(pb.waiting))
        out["classic_s"] = time.perf_counter() - t0 + out["classic_build_s"]
        out["classic_margin"] = old.margin
        prof = [b.render(a) for b, a in zip(bases, old.coefficients, strict=True)]
        out["classic_recomputed"] = stability_margin(pb, prof)
        out["ratio"] = out["classic_s"] / out["prefix_s"]
        out["agreement"] = abs(old.margin - new.margin)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 4000, 10_000, 100_000])
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--classic-max", type=int, default=10_000, help="largest N for today's LP")
    ap.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = ap.parse_args()
    results = []
    for n in args.sizes:
        r = run(n, args.robots, n <= args.classic_max)
        results.append(r)
        line = (
            f"{n:>8,} points x {args.robots} robots, {sum(r['cells']):,} aligned cells: "
            f"prefix LP {r['prefix_s']:7.2f} s (B* {r['prefix_margin']:.9g}, recomputed "
            f"{r['prefix_recomputed']:.9g}, {r['prefix_rows']} rows, {r['prefix_rounds']} rounds)"
        )
        if "classic_s" in r:
            line += (
                f"\n{'':>8}  classic LP {r['classic_s']:7.2f} s (B* {r['classic_margin']:.9g}, "
                f"{r['classic_nnz_per_row']:.0f} nnz/row)  -> {r['ratio']:.1f}x faster, "
                f"|ΔB*| = {r['agreement']:.2g}"
            )
            assert r["agreement"] <= 1e-9, r
        print(line, flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {"benchmark": "solve_aligned", "machine": machine(), "date": machine()["date"],
                 "results": results}, f, indent=1,
            )


if __name__ == "__main__":
    main()
