"""Benchmark ``persimon.controllers.solve`` against a straightforward baseline, in one run.

Baseline (what one would write first): coverage SAMPLED along each path (``--samples`` points
per robot, membership by distance), a DENSE Φ matrix, and the same margin LP (theory §4.1) handed
to ``scipy.optimize.linprog(method="highs")``. persimon: exact coverage arcs, sparse Φ, highspy
dual simplex with the period as an explicit variable, duplicate-row removal and row generation.

Accuracy is judged the same way for both: the margin recomputed from the returned speeds on the
EXACT coverage arcs (``persimon.controllers.stability_margin``).

    .venv/bin/python benchmarks/bench_solve.py            # the sizes of the issue
    .venv/bin/python benchmarks/bench_solve.py --quick    # a smaller run
    .venv/bin/python benchmarks/bench_solve.py --stages-only   # second-stage cost only

Second stage: each instance is solved with ``then="none"`` (the first LP only), ``"smooth"``
(the default) and ``"fastest"`` in one run; the cost of each later stage is printed as a
ratio to the first stage's seconds, with the speed changes between cells per robot.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy.optimize import linprog

from persimon.controllers import ControlProblem, RobotProblem, Status, solve, stability_margin
from persimon.geometry import ClosedPath, disk_coverage
from persimon.motion import SpeedProfile

RADIUS = 0.8
V_MIN, V_MAX = 0.2, 1.0


def make_instance(n_points: int, n_robots: int, seed: int = 0):
    """Robots on overlapping circles; points scattered inside the footprints, hot spots in p."""
    rng = np.random.default_rng(seed)
    ang = 2 * np.pi * np.arange(n_robots) / n_robots
    centres = 2.0 * np.column_stack((np.cos(ang), np.sin(ang)))
    paths = [ClosedPath.circle(c, 3.0, tolerance=1e-3) for c in centres]
    owner = rng.integers(0, n_robots, n_points)
    s = rng.uniform(0, paths[0].length, n_points)
    base = np.empty((n_points, 2))
    for r, path in enumerate(paths):
        k = owner == r
        base[k] = path.point_at(s[k])
    rad = 0.95 * RADIUS * np.sqrt(rng.uniform(0, 1, n_points))
    phi = rng.uniform(0, 2 * np.pi, n_points)
    xy = base + np.column_stack((rad * np.cos(phi), rad * np.sin(phi)))
    # Production: a low background plus two hot spots the controllers must slow down for.
    hot = np.exp(-np.sum((xy - [2.5, 0.5]) ** 2, axis=1)) + np.exp(
        -np.sum((xy - [-1.5, -2.0]) ** 2, axis=1)
    )
    p = 0.01 + 0.04 * hot
    return paths, xy, p


def persimon_problem(paths, xy, p, count: int) -> ControlProblem:
    robots = []
    for r, path in enumerate(paths):
        cov = disk_coverage(path, RADIUS, xy)
        robots.append(
            RobotProblem(
                f"r{r}",
                cov,
                np.ones(len(p)),
                np.array([0.0, path.length]),
                np.array([V_MIN]),
                np.array([V_MAX]),
                count=count,
                path=path,
                index=r,
            )
        )
    return ControlProblem(p, tuple(robots), xy)


def baseline(paths, xy, p, count: int, samples: int):
    """Sampled coverage, dense Φ, scipy.optimize.linprog: returns per-robot speeds per cell."""
    n = len(paths)
    N = len(p)
    blocks = []
    lams = []
    for path in paths:
        L = path.length
        s = (np.arange(samples) + 0.5) * L / samples
        pos = path.point_at(s)
        cell = np.minimum((s / (L / count)).astype(int), count - 1)
        onehot = np.zeros((samples, count))
        onehot[np.arange(samples), cell] = L / samples
        phi = np.zeros((N, count))
        for a in range(0, N, 2000):  # chunks keep the distance matrix in memory
            d2 = ((xy[a : a + 2000, None, :] - pos[None, :, :]) ** 2).sum(axis=2)
            phi[a : a + 2000] = (d2 <= RADIUS**2).astype(float) @ onehot
        blocks.append(phi)  # consumption c = 1
        lams.append(np.full(count, L / count))
    J = n * count
    n_var = J + n + 1
    # maximise B  <=>  minimise −B
    cost = np.zeros(n_var)
    cost[-1] = -1.0
    A_pts = np.hstack([*blocks, np.zeros((N, n)), -np.ones((N, 1))])
    rows = [-A_pts]
    rhs = [-p]
    for r in range(n):
        lo = np.zeros((count, n_var))
        hi = np.zeros((count, n_var))
        lo[:, r * count : (r + 1) * count] = -np.eye(count)  # −y + t/vmax <= 0
        lo[:, J + r] = 1.0 / V_MAX
        hi[:, r * count : (r + 1) * count] = np.eye(count)  # y − t/vmin <= 0
        hi[:, J + r] = -1.0 / V_MIN
        rows += [lo, hi]
        rhs += [np.zeros(count), np.zeros(count)]
    A_eq = np.zeros((n, n_var))
    for r in range(n):
        A_eq[r, r * count : (r + 1) * count] = lams[r]
    bounds = [(0, None)] * (J + n) + [(None, None)]
    res = linprog(
        cost,
        A_ub=np.vstack(rows),
        b_ub=np.concatenate(rhs),
        A_eq=A_eq,
        b_eq=np.ones(n),
        bounds=bounds,
        method="highs",
    )
    if res.status != 0:
        raise RuntimeError(f"baseline linprog failed: {res.message}")
    x = res.x
    speeds = []
    for r in range(n):
        alpha = x[r * count : (r + 1) * count] / x[J + r]
        speeds.append(np.clip(1.0 / alpha, V_MIN, V_MAX))
    return speeds, -res.fun


def run_compare(n_points: int, n_robots: int, count: int, samples: int, repeat: int) -> dict:
    paths, xy, p = make_instance(n_points, n_robots)
    # Best of `repeat` runs for both sides: the machine is shared, the minimum is the least
    # disturbed measurement.
    t_base = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        speeds, b_lp = baseline(paths, xy, p, count, samples)
        t_base = min(t_base, time.perf_counter() - t0)

    t_pers = t_cov = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        pb = persimon_problem(paths, xy, p, count)
        t_c = time.perf_counter() - t0
        sol = solve(pb)
        t = time.perf_counter() - t0
        if t < t_pers:
            t_pers, t_cov = t, t_c
    assert sol.status is Status.OPTIMAL, sol.message

    # Same exact arcs and sparse LP but every point row at once: where the speed-up comes from.
    t0 = time.perf_counter()
    full = solve(pb, row_generation=False)
    t_full = time.perf_counter() - t0

    # Accuracy of both, judged on the exact arcs.
    profiles = [
        SpeedProfile(np.linspace(0, path.length, count + 1), v)
        for path, v in zip(paths, speeds, strict=True)
    ]
    exact_base = stability_margin(pb, profiles)
    return {
        "n": n_points,
        "robots": n_robots,
        "cells": count,
        "baseline_s": t_base,
        "persimon_s": t_pers,
        "coverage_s": t_cov,
        "ratio": t_base / t_pers,
        "baseline_lp_margin": b_lp,
        "baseline_exact_margin": exact_base,
        "persimon_margin": sol.stability_margin,
        "stats": sol.stats,
        "full_s": t_full + t_cov,
        "full_margin": full.stability_margin,
    }


def run_alone(n_points: int, n_robots: int, count: int) -> dict:
    paths, xy, p = make_instance(n_points, n_robots)
    t0 = time.perf_counter()
    pb = persimon_problem(paths, xy, p, count)
    t_cov = time.perf_counter() - t0
    sol = solve(pb)
    t = time.perf_counter() - t0
    assert sol.status is Status.OPTIMAL, sol.message
    return {
        "n": n_points,
        "robots": n_robots,
        "cells": count,
        "persimon_s": t,
        "coverage_s": t_cov,
        "margin": sol.stability_margin,
        "constant_margin": sol.constant_speed.stability_margin
        if sol.constant_speed
        else float("nan"),
        "stats": sol.stats,
    }


# --------------------------------------------------------------------------- acceleration


def _with_accel(pb: ControlProblem, accel: float) -> ControlProblem:
    import dataclasses

    robots = tuple(
        dataclasses.replace(r, max_accel=np.array([accel]), max_decel=np.array([accel]))
        for r in pb.robots
    )
    return dataclasses.replace(pb, robots=robots)


def run_accel(n_points: int, n_robots: int, count: int, accels: list[float]) -> list[dict]:
    """The acceleration iterations (controllers/_accel.py) against the first stage.

    The first stage is the unconstrained solve of the same problem, measured in the same run
    (its LP seconds and its whole ``solve``); the acceleration stage's own seconds come from
    ``stats["acceleration"]`` of the limited solve, so the ratio is iterations / first stage.
    """
    paths, xy, p = make_instance(n_points, n_robots)
    pb = persimon_problem(paths, xy, p, count)
    t0 = time.perf_counter()
    free = solve(pb)
    t_free = time.perf_counter() - t0
    rows = []
    for a in accels:
        t0 = time.perf_counter()
        sol = solve(_with_accel(pb, a))
        t_all = time.perf_counter() - t0
        st = sol.stats["acceleration"]
        rows.append(
            {
                "accel": a,
                "status": sol.status.value,
                "margin": sol.stability_margin,
                "free_margin": free.stability_margin,
                "start": st["start_value"],
                "iterations": st["iterations"],
                "accepted": st["accepted"],
                "evaluations": st["evaluations"],
                "accel_s": st["seconds"],
                "first_stage_s": t_free,
                "first_lp_s": free.stats.get("lp_seconds", float("nan")),
                "total_s": t_all,
                "ratio": st["seconds"] / t_free,
            }
        )
    return rows


def run_demo_sweep(accels: list[float]) -> list[tuple[float, float, float, int, float]]:
    """Margin of the demo scenario against max_accel = max_decel (m/s²)."""
    import yaml

    from persimon.demo import demo_scenario_text
    from persimon.scenario import scenario_from_dict

    out = []
    for a in accels:
        doc = yaml.safe_load(demo_scenario_text())
        for r in doc["robots"]:
            r["speed"].pop("max_accel", None)
            r["speed"].pop("max_decel", None)
            if np.isfinite(a):
                r["speed"]["max_accel"] = a
                r["speed"]["max_decel"] = a
        t0 = time.perf_counter()
        sol = solve(scenario_from_dict(doc), "margin")
        st = sol.stats.get("acceleration", {})
        out.append(
            (a, sol.stability_margin, st.get("start_value", sol.stability_margin),
             int(st.get("iterations", 0)), time.perf_counter() - t0)
        )
    return out


def print_accel(args: argparse.Namespace) -> None:
    size = (2000, 4, 50) if args.quick else (10_000, 4, 100)
    accels = [0.5, 5.0] if args.quick else [0.2, 0.5, 2.0]
    n, nr, J = size
    print(f"\n== acceleration limits: {n:,} points x {nr} robots x {J} cells ==")
    for r in run_accel(n, nr, J, accels):
        print(
            f"max_accel = max_decel = {r['accel']:g} m/s²: margin {r['margin']:.6g} (LP optimum "
            f"made drivable {r['start']:.6g}, unconstrained {r['free_margin']:.6g}); "
            f"{r['iterations']} iterations ({r['accepted']} accepted, {r['evaluations']} "
            f"evaluations) {r['accel_s']:.2f} s = {r['ratio']:.1f}x the first stage "
            f"({r['first_stage_s']:.2f} s solve, LP {r['first_lp_s']:.2f} s)"
        )
    if args.demo_sweep:
        print("\n== demo scenario: margin against max_accel = max_decel ==")
        print("max_accel (m/s²) | margin | LP optimum made drivable | iterations | seconds")
        sweep = [0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 100.0, 1e4, 1e6, float("inf")]
        for a, m, m0, it, sec in run_demo_sweep(sweep):
            print(f"{a:g} | {m:.9g} | {m0:.9g} | {it} | {sec:.1f}")


def run_stages(label: str, problem) -> None:
    """Second-stage cost: ``then="none"`` (first stage only) beside smooth and fastest, one run."""
    print(f"\n== second stage: {label} (one run each, side by side) ==")
    base = None
    for then in ("none", "smooth", "fastest"):
        t0 = time.perf_counter()
        sol = solve(problem, then=then)
        wall = time.perf_counter() - t0
        assert sol.status is Status.OPTIMAL, sol.message
        stages = sol.stats["stages"]
        first = stages[0]["seconds"]
        base = wall if base is None else base
        later = ", ".join(
            f"{st['stage']} {st['seconds']:.3f} s ({st['seconds'] / first:.2f}x first)"
            for st in stages[1:]
        )
        changes = []
        for r in sol.robots:
            v = r.profile.speed
            jump = np.abs(np.diff(np.r_[v, v[:1]])) > 1e-6 * v.max()
            changes.append(f"{int(jump.sum())}/{v.size}")
        print(
            f"--then {then:8s} total {wall:6.2f} s ({wall / base:.2f}x none); first stage "
            f"{first:.3f} s{'; ' + later if later else ''}; margin {sol.stability_margin:.9g}; "
            f"speed changes per robot {' '.join(changes)}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes (about a minute)")
    ap.add_argument("--samples", type=int, default=2000, help="baseline samples per robot")
    ap.add_argument("--repeat", type=int, default=2, help="best of this many timed runs")
    ap.add_argument("--skip-million", action="store_true", help="skip the 1,000,000-point run")
    ap.add_argument(
        "--accel-only", action="store_true", help="only the acceleration-limit section"
    )
    ap.add_argument(
        "--demo-sweep", action="store_true", help="also the demo's margin against max_accel"
    )
    ap.add_argument(
        "--stages-only", action="store_true", help="only the second-stage cost (demo + instance)"
    )
    ap.add_argument("--table", action="store_true",
                    help="only the README table's runs (side by side, then persimon alone)")
    ap.add_argument("--json", default=None, help="write the table's figures to this JSON file")
    args = ap.parse_args()
    if args.accel_only:
        print_accel(args)
        return
    from persimon.demo import demo_scenario

    if not args.table:
        run_stages("demo scenario", ControlProblem.from_scenario(demo_scenario()))
        n0, nr0, J0 = (2000, 4, 50) if args.quick or args.stages_only else (10_000, 4, 100)
        run_stages(f"{n0:,} points x {nr0} robots x {J0} cells",
                   persimon_problem(*make_instance(n0, nr0), J0))
    if args.stages_only:
        return
    if args.quick:
        cmp_size, big = (2000, 4, 50), [(20_000, 4, 100)]
    else:
        cmp_size = (10_000, 4, 100)
        big = [(100_000, 4, 200)] + ([] if args.skip_million else [(1_000_000, 4, 200)])

    n, nr, J = cmp_size
    c = run_compare(n, nr, J, args.samples, args.repeat)
    print(f"\n== side by side: {n:,} points x {nr} robots x {J} cells (best of {args.repeat}) ==")
    print(
        f"baseline (sampled {args.samples}/robot, dense, scipy linprog): {c['baseline_s']:8.2f} s"
        f"   margin: LP {c['baseline_lp_margin']:.6g}, exact {c['baseline_exact_margin']:.6g}"
    )
    print(
        f"persimon (exact arcs, sparse, highspy):                 {c['persimon_s']:8.2f} s"
        f"   margin: exact {c['persimon_margin']:.6g}  (coverage {c['coverage_s']:.2f} s)"
    )
    print(
        f"persimon, all rows at once (no row generation):         {c['full_s']:8.2f} s"
        f"   margin: exact {c['full_margin']:.6g}"
    )
    print(
        f"speed-up: {c['ratio']:.1f}x   accuracy: persimon − baseline (exact margins) = "
        f"{c['persimon_margin'] - c['baseline_exact_margin']:+.3g}"
    )
    print(
        f"persimon LP: {c['stats'].get('rows_used')} of {c['stats'].get('rows_distinct')} "
        f"distinct rows, {c['stats'].get('rounds')} rounds"
    )
    doc: dict = {"benchmark": "solve", "samples": args.samples, "repeat": args.repeat,
                 "compare": {"n": n, "robots": nr, "cells": J,
                             **{k: v for k, v in c.items() if k != "stats"},
                             "rows_used": c["stats"].get("rows_used"),
                             "rows_distinct": c["stats"].get("rows_distinct")},
                 "alone": []}
    for n, nr, J in big:
        r = run_alone(n, nr, J)
        doc["alone"].append({"n": n, "robots": nr, "cells": J,
                             **{k: v for k, v in r.items() if k != "stats"},
                             "lp_s": r["stats"].get("lp_seconds"),
                             "rows_used": r["stats"].get("rows_used"),
                             "rows_distinct": r["stats"].get("rows_distinct")})
        print(f"\n== persimon alone: {n:,} points x {nr} robots x {J} cells ==")
        print(
            f"total {r['persimon_s']:.2f} s (coverage {r['coverage_s']:.2f} s, LP "
            f"{r['stats'].get('lp_seconds', float('nan')):.2f} s); margin {r['margin']:.6g} "
            f"(constant max speed {r['constant_margin']:.6g}); rows used "
            f"{r['stats'].get('rows_used')} of {r['stats'].get('rows_distinct')}, "
            f"{r['stats'].get('rounds')} rounds"
        )
    if args.json:
        from _machine import machine

        m = machine()
        doc.update(machine=m, date=m["date"])
        with open(args.json, "w") as f:
            json.dump(doc, f, indent=1, default=float)
    if not args.table:
        print_accel(args)


if __name__ == "__main__":
    main()
