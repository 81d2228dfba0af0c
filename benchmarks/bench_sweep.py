"""Benchmark: sweep throughput on 1 against 2 workers (loky and a Dask LocalCluster).

Run:  .venv/bin/python benchmarks/bench_sweep.py [--points 8] [--duration 600]

The sweep is a grid of ``--points`` production scales on the demo scenario (about 1,900
points, 3 robots); each point solves the margin LP and simulates ``--duration`` seconds.
Baseline, in the same run: the serial sweep (one process). Then joblib/loky with 2 worker
processes, then a ``dask.distributed`` LocalCluster with 2 worker processes (cluster start-up
not timed). Every table is checked equal to the serial one (the seconds column aside).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from persimon.sweep import read_rows, run_sweep, sweep_from_dict

DEMO = Path(__file__).resolve().parents[1] / "src" / "persimon" / "demo" / "scenario.yaml"


def _strip(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=8)
    ap.add_argument("--duration", type=float, default=600.0)
    args = ap.parse_args()
    spec = sweep_from_dict({"scenario": str(DEMO), "duration": args.duration, "grid": {
        "production_scale": [0.5 + 0.05 * i for i in range(args.points)]}})
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        run_sweep(spec, Path(d) / "serial.csv")
        serial = time.perf_counter() - t0
        ref = _strip(read_rows(Path(d) / "serial.csv"))
        print(f"serial      : {args.points / serial:.2f} points/s ({serial:.2f} s)")
        t0 = time.perf_counter()
        run_sweep(spec, Path(d) / "loky.csv", jobs=2)
        loky = time.perf_counter() - t0
        assert _strip(read_rows(Path(d) / "loky.csv")) == ref
        print(f"loky, 2     : {args.points / loky:.2f} points/s ({loky:.2f} s), "
              f"speed-up {serial / loky:.2f}")
        from distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster:
            t0 = time.perf_counter()
            run_sweep(spec, Path(d) / "dask.csv", dask=cluster.scheduler_address)
            dask = time.perf_counter() - t0
        assert _strip(read_rows(Path(d) / "dask.csv")) == ref
        print(f"dask, 2     : {args.points / dask:.2f} points/s ({dask:.2f} s), "
              f"speed-up {serial / dask:.2f}")


if __name__ == "__main__":
    main()
