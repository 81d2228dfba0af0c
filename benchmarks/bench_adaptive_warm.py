"""Warm vs cold re-plans of the adaptive run (issue 17), side by side in the same run.

The adaptive run re-solves the margin LP with a new production estimate every few laps. The
warm re-planner keeps one HiGHS model and its basis and changes only the point rows' bounds;
the cold one builds the same LP afresh for every re-plan. Both solve the same sequence of
estimates (the truth times a random factor in [0.8, 1.2] per point, as early estimates are);
the table gives the time per re-plan (HiGHS model build + solve + recovered margin), the
simplex iterations, the speed-up and the largest margin difference (they must agree to the
solver tolerance). Also ``persimon.controllers.solve(..., then="none")`` (the library's
first-stage margin LP, which the adaptive run calls cold) for the same estimates.

    .venv/bin/python benchmarks/bench_adaptive_warm.py [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import Any

import numpy as np

from persimon.controllers import ControlProblem, solve
from persimon.scenario import scenario_from_dict
from persimon.sim._adaptive_lp import MarginReplanner


def scenario(n_side: int, cells: int, robots: int) -> Any:
    """Robots on concentric circles over an ``n_side²`` grid with a production hot spot."""
    xs = np.linspace(-10.0, 10.0, n_side)
    xy = np.array([[x, y] for y in xs for x in xs])
    rs = [3.0 + 6.0 * k / max(robots - 1, 1) for k in range(robots)]
    keep = np.min([np.abs(np.hypot(xy[:, 0], xy[:, 1]) - r) for r in rs], axis=0) < 1.8
    xy = xy[keep]
    return scenario_from_dict({
        "points": {"xy": xy.tolist(), "production": {"base": 0.01, "bumps": [
            {"center": [6.0, 0.0], "sigma": 1.5, "amplitude": 0.2}]}},
        "robots": [{"name": f"r{k}", "path": {"circle": {"center": [0, 0], "radius": r}},
                    "footprint": {"radius": 2.0}, "consumption": 1.0,
                    "speed": {"min": 0.1, "max": 1.0},
                    "basis": {"kind": "rectangular", "count": cells}}
                   for k, r in enumerate(rs)],
    })


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    # The cold LP without row generation grows fast: ~7000 points x 900 cells took > 10 min
    # for its 20 cold re-plans on the shared machine, so the cases stop at 4000 points.
    cases = [(40, 60, 1)] if args.quick else [(40, 60, 1), (80, 200, 2)]
    replans = 10 if args.quick else 20
    print(f"{'points':>7} {'cells':>6} {'R':>2} | {'cold ms':>8} {'warm ms':>8} {'speed-up':>8}"
          f" | {'cold it':>7} {'warm it':>7} | {'solve(none) ms':>14} | {'max |ΔB|':>9}")
    for n_side, cells, R in cases:
        sc = scenario(n_side, cells, R)
        base = ControlProblem.from_scenario(sc)
        p = base.production
        rng = np.random.default_rng(0)
        ests = [p * rng.uniform(0.8, 1.2, p.size) for _ in range(replans)]
        res = {}
        for warm in (False, True):
            lp = MarginReplanner(base, warm=warm)
            lp.solve(p)  # the initial plan (not timed): both start from a solved model
            t0 = time.perf_counter()
            out = [lp.solve(q) for q in ests]
            res[warm] = ((time.perf_counter() - t0) / replans, out, lp.iterations[1:])
        t0 = time.perf_counter()
        lib = [solve(dataclasses.replace(base, production=q), "margin", then="none")
               for q in ests[:5]]
        t_lib = (time.perf_counter() - t0) / 5
        dB = max(abs(a[1] - b[1]) for a, b in zip(res[False][1], res[True][1], strict=True))
        dB = max(dB, max(abs(s.stability_margin - a[1]) for s, a in zip(lib, res[True][1],
                                                                         strict=False)))
        cold, warm = res[False][0], res[True][0]
        print(f"{p.size:>7} {cells * R:>6} {R:>2} | {1e3 * cold:>8.1f} {1e3 * warm:>8.1f} "
              f"{cold / warm:>7.1f}x | {np.mean(res[False][2]):>7.0f} {np.mean(res[True][2]):>7.0f}"
              f" | {1e3 * t_lib:>14.1f} | {dB:>9.2e}")


if __name__ == "__main__":
    main()
