"""End to end at scale: load a CSV scenario, coverage, solve, 20 laps of exact simulation.

The instance is the one of ``bench_solve.py`` (four robots on overlapping circles, disk
footprints, hot spots in ``p``) with ``--cells`` rectangular cells per robot, written as a
YAML scenario with its points in a CSV file. The run happens in a child process so that its
peak memory is its own: the figures are printed like ``/usr/bin/time -v`` (wall clock, user
and system CPU, maximum resident set size from ``getrusage(RUSAGE_CHILDREN)``), with the time
of every stage. A watchdog kills the child above ``--max-rss-gb`` (the machine is shared).

    .venv/bin/python benchmarks/bench_scale.py --points 2000000
    .venv/bin/python benchmarks/bench_scale.py --points 10000000 --stages coverage,solve
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from _machine import machine

HERE = Path(__file__).resolve().parent


def write_instance(folder: Path, n_points: int, cells: int, seed: int = 0) -> Path:
    """The bench_solve instance as ``scenario.yaml`` + ``points.csv`` in ``folder``."""
    sys.path.insert(0, str(HERE))
    from bench_solve import RADIUS, V_MAX, V_MIN, make_instance

    _, xy, p = make_instance(n_points, 4, seed)
    with open(folder / "points.csv", "w") as f:
        f.write("x,y,production\n")
        np.savetxt(f, np.column_stack((xy, p)), delimiter=",", fmt="%.9g")
    robots = []
    for r in range(4):
        a = 2 * np.pi * r / 4
        cx, cy = 2.0 * np.cos(a), 2.0 * np.sin(a)
        robots.append(
            f"  - name: r{r}\n"
            f"    path: {{circle: {{center: [{cx:.12g}, {cy:.12g}], radius: 3.0}}, "
            f"tolerance: 1.0e-3}}\n"
            f"    footprint: {{radius: {RADIUS}}}\n"
            f"    consumption: 1.0\n"
            f"    speed: {{min: {V_MIN}, max: {V_MAX}}}\n"
            f"    basis: {{kind: rectangular, count: {cells}}}\n"
        )
    text = "points:\n  csv: points.csv\nrobots:\n" + "".join(robots)
    (folder / "scenario.yaml").write_text(text)
    return folder / "scenario.yaml"


def _rss() -> int:
    """Peak resident set size of this process so far (kB)."""
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)


def _stage(out: dict, name: str, since: float) -> None:
    """Record stage ``name``: wall seconds since ``since``, CPU so far, peak RSS so far."""
    out[f"{name}_s"] = time.perf_counter() - since
    out[f"{name}_cpu_s"] = time.process_time()
    out[f"{name}_rss_kb"] = _rss()


def _solve_stage(out: dict, problem: object) -> object:
    """Time ``persimon.controllers.solve(problem)`` and record its outcome."""
    from persimon.controllers import solve

    t = time.perf_counter()
    sol = solve(problem)
    _stage(out, "solve", t)
    out["status"] = sol.status.value
    out["margin"] = sol.stability_margin
    out["lp_s"] = sol.stats.get("lp_seconds")
    out["rows_used"] = sol.stats.get("rows_used")
    return sol


def child(path: str, stages: list[str], laps: int) -> None:
    """The measured run: every stage timed, figures as one JSON line on stdout."""
    out: dict = {}
    t0 = time.perf_counter()
    if path.startswith("arrays:"):
        _arrays_child(int(path.split(":")[1]), stages, out, t0)
        return
    from persimon.scenario import load_scenario

    sc = load_scenario(path)
    _stage(out, "load", t0)
    out["points"] = int(sc.points.production.size)
    t = time.perf_counter()
    arcs = sc.coverage()
    _stage(out, "coverage", t)
    out["arcs"] = int(sum(a.n_arcs for a in arcs))
    if "solve" in stages:
        sol: Any = _solve_stage(out, sc)
        if "simulate" in stages:
            from persimon.sim import simulate

            duration = laps * max(r.period for r in sol.robots)
            t = time.perf_counter()
            res = simulate(sc, sol, duration)
            _stage(out, "simulate", t)
            out["events"] = res.n_events
            out["peak_field"] = res.peak_field
    out["total_s"] = time.perf_counter() - t0
    print(json.dumps(out))


def _blocked_problem(paths, xy, p, cells: int, block: int):  # type: ignore[no-untyped-def]
    """bench_solve's problem with ``disk_coverage`` run on blocks of ``block`` points.

    The arcs of consecutive blocks are joined (indptr shifted): the same arcs as one call,
    with the coverage's candidate arrays bounded by the block instead of all points.
    """
    from bench_solve import RADIUS, V_MAX, V_MIN

    from persimon.controllers import ControlProblem, RobotProblem
    from persimon.geometry import CoverageArcs, disk_coverage

    robots = []
    N = len(p)
    for r, path in enumerate(paths):
        parts = [disk_coverage(path, RADIUS, xy[i : i + block]) for i in range(0, N, block)]
        counts = np.concatenate([np.diff(np.asarray(a.indptr)) for a in parts])
        indptr = np.concatenate(([0], np.cumsum(counts)))
        start = np.concatenate([np.asarray(a.start) for a in parts])
        end = np.concatenate([np.asarray(a.end) for a in parts])
        cov = CoverageArcs(parts[0].length, N, indptr, start, end)
        del parts
        robots.append(RobotProblem(f"r{r}", cov, np.ones(N), np.array([0.0, path.length]),
                                   np.array([V_MIN]), np.array([V_MAX]), count=cells, index=r))
    return ControlProblem(p, tuple(robots), xy)


def _arrays_child(n_points: int, stages: list[str], out: dict, t0: float,
                  block: int = 1_000_000) -> None:
    """Coverage (in blocks of points) and solve from arrays: the 10^7-point case."""
    sys.path.insert(0, str(HERE))
    from bench_solve import make_instance

    paths, xy, p = make_instance(n_points, 4)
    _stage(out, "load", t0)
    out["points"] = n_points
    t = time.perf_counter()
    pb = _blocked_problem(paths, xy, p, 200, block)
    _stage(out, "coverage", t)
    out["arcs"] = int(sum(r.arcs.n_arcs for r in pb.robots))
    if "solve" in stages:
        _solve_stage(out, pb)
    out["total_s"] = time.perf_counter() - t0
    print(json.dumps(out))


def _watch(proc: subprocess.Popen[str], limit_kb: int, hit: list[int]) -> None:
    while proc.poll() is None:
        try:
            with open(f"/proc/{proc.pid}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        rss = int(line.split()[1])
                        if rss > limit_kb:
                            hit.append(rss)
                            proc.kill()
        except OSError:
            return
        time.sleep(0.2)


def run(
    n_points: int, cells: int, stages: list[str], laps: int, max_rss_gb: float, arrays: bool
) -> dict:
    with tempfile.TemporaryDirectory(prefix="persimon-scale-") as tmp:
        t = time.perf_counter()
        if arrays:
            path, size_mb = f"arrays:{n_points}", 0.0
        else:
            path = str(write_instance(Path(tmp), n_points, cells))
            size_mb = (Path(tmp) / "points.csv").stat().st_size / 1e6
        write_s = time.perf_counter() - t
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        proc = subprocess.Popen(
            [sys.executable, __file__, "--child", str(path), "--stages", ",".join(stages),
             "--laps", str(laps)],
            stdout=subprocess.PIPE, text=True,
        )
        hit: list[int] = []
        watch = threading.Thread(target=_watch, args=(proc, int(max_rss_gb * 2**20), hit))
        watch.start()
        stdout, _ = proc.communicate()
        watch.join()
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    fig = json.loads(stdout.strip().splitlines()[-1]) if proc.returncode == 0 else {}
    fig.update(
        arrays=arrays, n=n_points, cells=cells, stages=stages, laps=laps, csv_mb=size_mb,
        write_s=write_s,
        wall_s=wall, user_s=after.ru_utime - before.ru_utime,
        system_s=after.ru_stime - before.ru_stime,
        # ru_maxrss of the children is the largest child's peak (kB on Linux).
        max_rss_kb=after.ru_maxrss, returncode=proc.returncode,
        killed_at_kb=hit[0] if hit else None,
    )
    return fig


def report(f: dict) -> None:
    print(f"\n== {f['n']:,} points x 4 robots x {f['cells']} cells, stages {','.join(f['stages'])}"
          f" ({f['csv_mb']:.0f} MB of CSV) ==")
    if f["returncode"] != 0:
        why = f" (killed above {f['killed_at_kb'] / 2**20:.1f} GB)" if f["killed_at_kb"] else ""
        print(f"child failed with status {f['returncode']}{why}")
    cpu = 0.0
    for k in ("load", "coverage", "solve", "simulate"):
        if f"{k}_s" in f:
            c = f[f"{k}_cpu_s"] - cpu
            cpu = f[f"{k}_cpu_s"]
            print(f"\t{k:<10}: {f[k + '_s']:8.2f} s wall, {c:7.2f} s CPU, peak RSS so far "
                  f"{f[k + '_rss_kb'] / 2**20:.2f} GiB")
    if "margin" in f:
        print(f"\tsolve: {f['status']}, margin {f['margin']:.6g}, LP {f['lp_s']:.2f} s, "
              f"{f['rows_used']} rows; simulate: {f.get('events', 0):,} point-events")
    print(f"\tUser time (seconds): {f['user_s']:.2f}")
    print(f"\tSystem time (seconds): {f['system_s']:.2f}")
    m, s = divmod(f["wall_s"], 60)
    print(f"\tElapsed (wall clock) time (h:mm:ss or m:ss): {int(m)}:{s:05.2f}")
    print(f"\tMaximum resident set size (kbytes): {f['max_rss_kb']}")
    print(f"\t(peak {f['max_rss_kb'] / 2**20:.2f} GiB = {f['max_rss_kb'] * 1024 / 1e9:.2f} GB)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, nargs="+", default=[2_000_000])
    ap.add_argument("--cells", type=int, default=200)
    ap.add_argument("--stages", default="coverage,solve,simulate")
    ap.add_argument("--laps", type=int, default=20)
    ap.add_argument("--max-rss-gb", type=float, default=7.5)
    ap.add_argument("--json", default=None)
    ap.add_argument("--arrays", action="store_true",
                    help="no scenario file: points and coverage from arrays (coverage, solve)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    stages = args.stages.split(",")
    if args.child:
        child(args.child, stages, args.laps)
        return
    results = []
    for n in args.points:
        f = run(n, args.cells, stages, args.laps, args.max_rss_gb, args.arrays)
        report(f)
        results.append(f)
    if args.json:
        m = machine()
        with open(args.json, "w") as fh:
            json.dump({"benchmark": "scale", "machine": m, "date": m["date"], "results": results},
                      fh, indent=1)


if __name__ == "__main__":
    main()
