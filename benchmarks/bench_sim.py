"""Exact event-driven simulation against the fixed-step baseline, in one run.

Usage::

    .venv/bin/python benchmarks/bench_sim.py            # 20,000 points x 3 robots x 20 laps
    .venv/bin/python benchmarks/bench_sim.py --quick    # a smaller version (seconds)

1. Builds a field of N points around three paths (two circles and a self-crossing bowtie,
   disk footprints of 1.5 m, exact arcs from ``persimon.geometry.disk_coverage``), speed
   profiles of 16 cells, and consumption that makes every point stable with margin p/2.
2. Runs the exact simulator over 20 laps of the slowest robot.
3. Halves the fixed-step ``dt`` until (a) its peak field is within 0.1% of the exact peak,
   then further until (b) every point's peak is within 0.1% of the exact peak field (short
   grazing arcs that a step can miss make (b) much stricter), and reports the time of each
   of those runs next to the exact one (ratio = how much faster exact is).
4. Reports the event rate (point-events per second) of the exact simulator at 100,000 points,
   numpy scan against the compiled (numba) scan in the same run, with the fixed setup.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from _machine import machine

from persimon.geometry import ClosedPath, disk_coverage
from persimon.motion import SpeedProfile, Trajectory
from persimon.sim import simulate_arrays, simulate_fixed_step


def build(n_points: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    paths = [
        ClosedPath.circle([0.0, 0.0], 10.0, tolerance=1e-3),
        ClosedPath.circle([9.0, 0.0], 8.0, tolerance=1e-3),
        ClosedPath.polyline([[-6.0, -7.0], [14.0, 7.0], [14.0, -7.0], [-6.0, 7.0]]),
    ]
    rho = 1.5
    # Sample points near the paths: a random arc position plus an offset inside the disk.
    xy = []
    while sum(len(x) for x in xy) < n_points:
        r = int(rng.integers(len(paths)))
        s = rng.uniform(0, paths[r].length, n_points)
        ang = rng.uniform(0, 2 * np.pi, n_points)
        rad = 0.95 * rho * np.sqrt(rng.uniform(0, 1, n_points))
        xy.append(paths[r].point_at(s) + rad[:, None] * np.c_[np.cos(ang), np.sin(ang)])
    pts = np.concatenate(xy)[:n_points]
    arcs = [disk_coverage(p, rho, pts) for p in paths]
    profiles = []
    for p in paths:
        b = np.linspace(0.0, p.length, 17)
        profiles.append(SpeedProfile(b, rng.uniform(0.6, 1.8, 16)))
    prod = rng.uniform(0.005, 0.015, n_points)
    frac = np.stack([np.asarray(a.tau(pr)) / pr.period for a, pr in zip(arcs, profiles,
                                                                        strict=True)])
    share = frac.sum(axis=0)
    # Same consumption for every robot at a point: sum_r c tau_r / T_r = 1.5 p.
    c_pt = 1.5 * prod / np.maximum(share, 1e-12)
    cons = np.repeat(c_pt[None, :], len(paths), axis=0)
    laps = 20
    duration = laps * max(pr.period for pr in profiles)
    starts = rng.uniform(0, 1, len(paths)) * np.array([p.length for p in paths])
    trs = [Trajectory.from_profile(pr, float(s0), duration)
           for pr, s0 in zip(profiles, starts, strict=True)]
    return {"arcs": arcs, "cons": cons, "prod": prod, "trs": trs, "duration": duration,
            "profiles": profiles, "n_arcs": sum(a.n_arcs for a in arcs)}


def timed(fn, repeat: int = 1):  # type: ignore[no-untyped-def]
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2,000 points, 10,000 for the rate")
    ap.add_argument("--points", type=int, default=None)
    ap.add_argument("--rate-points", type=int, default=None)
    ap.add_argument("--rate-only", action="store_true", help="only the event-rate section")
    ap.add_argument("--json", default=None, help="write the event-rate figures to this file")
    args = ap.parse_args()
    n = args.points or (2_000 if args.quick else 20_000)
    n_rate = args.rate_points or (10_000 if args.quick else 100_000)

    if args.rate_only:
        n = 0
    w = build(n) if n else None
    if w is None:
        _rate_section(args, n_rate, {})
        return
    print(f"scenario: {n} points x 3 robots x 20 laps ({w['duration']:.1f} s), "
          f"{w['n_arcs']} arcs, periods {[round(p.period, 2) for p in w['profiles']]} s")
    run = lambda: simulate_arrays(w["arcs"], w["cons"], w["prod"], w["trs"],  # noqa: E731
                                  w["duration"])
    exact, t_exact = timed(run, repeat=3)
    peak = exact.peak_field
    print(f"exact      : peak {peak:.6f}  {exact.n_events} point-events  {t_exact:.3f} s")

    def fixed(dt: float):  # type: ignore[no-untyped-def]
        fs, t_fs = timed(lambda: simulate_fixed_step(
            w["arcs"], w["cons"], w["prod"], w["trs"], w["duration"], dt))
        e_peak = abs(fs.peak_field - peak) / peak
        e_pts = float(np.max(np.abs(fs.peak_per_point - exact.peak_per_point))) / peak
        print(f"fixed-step : dt {dt:.5f} s  peak {fs.peak_field:.6f}  peak error "
              f"{100 * e_peak:.3f}%  worst point-peak error {100 * e_pts:.3f}%  {t_fs:.2f} s",
              flush=True)
        return e_peak, e_pts, t_fs

    # (a) The brief's criterion: halve dt until the fixed-step PEAK FIELD is within 0.1%.
    dt = min(p.period for p in w["profiles"]) / 100.0
    while True:
        e_peak, e_pts, t_fs = fixed(dt)
        if e_peak <= 1e-3:
            break
        dt /= 2.0
    dt_a, t_a = dt, t_fs
    # (b) Stricter: every point's peak within 0.1% of the peak field. The error is O(dt),
    # so jump by the halvings the last error asks for, then keep halving until it holds.
    while e_pts > 1e-3:
        dt /= 2.0 ** max(1, int(np.ceil(np.log2(e_pts / 1e-3))))
        e_peak, e_pts, t_fs = fixed(dt)
    dt_b, t_b = dt, t_fs
    # The jump may overshoot: double back while the criterion still holds, so (b) is timed
    # at the largest dt = dt0 / 2^k that meets it.
    while 2.0 * dt < dt_a:
        e_peak, e_pts, t_fs = fixed(2.0 * dt)
        if e_pts > 1e-3:
            break
        dt *= 2.0
        dt_b, t_b = dt, t_fs
    print(f"(a) peak field within 0.1%      : exact {t_exact:.3f} s, fixed-step {t_a:.2f} s "
          f"(dt = {dt_a:.5f} s): exact is {t_a / t_exact:.0f}x faster")
    print(f"(b) every point's peak within 0.1%: exact {t_exact:.3f} s, fixed-step {t_b:.2f} s "
          f"(dt = {dt_b:.5f} s): exact is {t_b / t_exact:.0f}x faster")

    exact_vs_fixed = {"points": n, "events": exact.n_events, "exact_s": t_exact,
                      "peak": peak, "a_dt": dt_a, "a_s": t_a, "b_dt": dt_b, "b_s": t_b,
                      "a_worst_point_error": _worst(w, exact, dt_a)}
    _rate_section(args, n_rate, {"exact_vs_fixed": exact_vs_fixed})


def _worst(w: dict, exact, dt: float) -> float:  # type: ignore[no-untyped-def]
    """Worst point-peak error of the fixed-step run at ``dt`` (relative to the peak)."""
    fs = simulate_fixed_step(w["arcs"], w["cons"], w["prod"], w["trs"], w["duration"], dt)
    return float(np.max(np.abs(fs.peak_per_point - exact.peak_per_point))) / exact.peak_field


def _rate_section(args: argparse.Namespace, n_rate: int, extra: dict) -> None:
    rate = event_rate(n_rate)
    print(f"event rate : {n_rate} points x 3 robots x 20 laps, {rate['events']} point-events "
          f"(coverage cached; best of 3, wall / CPU seconds)")
    for be in ("numpy", "numba"):
        r = rate[be]
        print(f"  {be:5s} scan: {r['wall_s']:.3f} s wall ({r['events_per_s']:.3g} events/s), "
              f"{r['cpu_s']:.3f} s CPU ({r['events_per_cpu_s']:.3g} events/CPU-s); empty "
              f"horizon {r['setup_s']:.3f} s (first call in the process {r['first_s']:.3f} s)")
    print(f"  numba run outside the compiled chunks (its fixed setup): "
          f"{rate['numba']['outside_kernel_s']:.3f} s; load average {os.getloadavg()[0]:.1f}")
    print(f"  numba / numpy: {rate['speedup_wall']:.1f}x (wall), {rate['speedup_cpu']:.1f}x "
          f"(CPU); largest difference {rate['max_diff']:.2g} (relative to the peak)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"benchmark": "sim", "machine": machine(), "date": machine()["date"],
                       "event_rate": rate, **extra}, f, indent=1)


def event_rate(n_points: int) -> dict:
    """The library's simulate on a scenario (coverage cached), numpy scan vs numba scan.

    ``setup_s`` is the same call over a horizon too short for any event (validation,
    trajectories, chunk planning, and a pass over every point's arcs per chunk);
    ``outside_kernel_s`` the full run's wall time outside the compiled chunks (its fixed
    part); ``first_s`` the first call of the process, which for numba also imports numba and
    loads the compiled code.
    """
    import persimon.sim._simulate as sm
    from persimon.sim._events import integrate
    from persimon.sim._scan import FusedScan

    # Time inside the compiled kernel's chunks: the rest of a call is its fixed part
    # (validation, trajectories clipped to the run, arrays laid out, chunk planning).
    in_chunks = [0.0]
    chunk = FusedScan.chunk

    def timed_chunk(self, *a, **k):  # type: ignore[no-untyped-def]
        t = time.perf_counter()
        try:
            return chunk(self, *a, **k)
        finally:
            in_chunks[0] += time.perf_counter() - t

    FusedScan.chunk = timed_chunk  # type: ignore[method-assign]

    w = build(n_points, seed=1)
    out: dict = {"points": n_points}
    res = {}
    for be in ("numpy", "numba"):
        # The library's simulate_arrays with the scan pinned to one backend.
        sm.integrate = lambda *a, _be=be, **k: integrate(*a, backend=_be, **k)  # type: ignore
        t0 = time.perf_counter()
        simulate_arrays(w["arcs"], w["cons"], w["prod"], w["trs"], 1e-9)
        first = time.perf_counter() - t0
        _, setup = timed(lambda: simulate_arrays(w["arcs"], w["cons"], w["prod"], w["trs"],
                                                 1e-9), repeat=3)
        best_wall = best_cpu = outside = np.inf
        for _ in range(3):
            in_chunks[0] = 0.0
            t0, c0 = time.perf_counter(), time.process_time()
            r = simulate_arrays(w["arcs"], w["cons"], w["prod"], w["trs"], w["duration"])
            wall = time.perf_counter() - t0
            best_wall = min(best_wall, wall)
            best_cpu = min(best_cpu, time.process_time() - c0)
            if be == "numba":
                outside = min(outside, wall - in_chunks[0])
        res[be] = r
        out[be] = {"wall_s": best_wall, "cpu_s": best_cpu, "setup_s": setup, "first_s": first,
                   "outside_kernel_s": None if be == "numpy" else outside,
                   "events_per_s": r.n_events / best_wall,
                   "events_per_cpu_s": r.n_events / best_cpu}
    sm.integrate = integrate  # type: ignore[assignment]
    FusedScan.chunk = chunk  # type: ignore[method-assign]
    a, b = res["numba"], res["numpy"]
    assert a.n_events == b.n_events
    out["events"] = a.n_events
    scale = b.peak_field
    out["max_diff"] = max(
        float(np.max(np.abs(a.peak_per_point - b.peak_per_point))) / scale,
        float(np.max(np.abs(a.final_field - b.final_field))) / scale,
        float(np.max(np.abs(a.max_field - b.max_field))) / scale,
    )
    assert out["max_diff"] <= 1e-12, out["max_diff"]
    out["speedup_wall"] = out["numpy"]["wall_s"] / out["numba"]["wall_s"]
    out["speedup_cpu"] = out["numpy"]["cpu_s"] / out["numba"]["cpu_s"]
    return out


if __name__ == "__main__":
    main()
