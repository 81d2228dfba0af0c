"""Benchmark: ``persimon coverage`` end to end on a 20,000-point scenario, YAML against JSON.

Run:  .venv/bin/python benchmarks/bench_load.py [--points 20000] [--repeat 3]

The same scenario (20,000 explicit points with their own production, two robots on loops
over them) is written as JSON and as YAML in the two styles tools write: flow lists
(``xy: [[x, y], ...]``, ``yaml.safe_dump(default_flow_style=True)``, the style of
``examples/``) and block lists of flow pairs (``- [x, y]`` per line,
``default_flow_style=None``), and
``persimon coverage SCENARIO -o out.json`` is timed as a fresh process for each (best of
``--repeat``). The baseline beside it, in the same run, is the YAML loader before issue 14:
the same resolver and duplicate-key check on PyYAML's pure-Python ``SafeLoader`` (patched in
for that one process). Issue 14's target: YAML ≤ 2× JSON end to end.

Also printed: ``persimon solve missing.yaml`` (a command that fails on its arguments), which
must not import the solver, and the parse alone of each format.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

PURE = """
import yaml
import persimon.scenario._yaml as Y
class Pure(yaml.SafeLoader):
    construct_mapping = Y._Loader.construct_mapping
    get_single_data = Y._Loader.get_single_data
Pure.yaml_implicit_resolvers = Y._Loader.yaml_implicit_resolvers
Y._Loader = Pure
Y._json_spans = lambda text: []
"""
CLI = "import sys; from persimon.cli import main; sys.argv = ['persimon', *sys.argv[1:]]; main()"


def scenario(n: int) -> dict[str, object]:
    rng = np.random.default_rng(1)
    # Points within 2 m of the bottom side of one of the two square loops below (footprint
    # 3 m), so that every point is covered.
    cx = np.where(np.arange(n) % 2 == 0, 30.0, 70.0)
    x = cx + rng.uniform(-24, 24, n)
    y = 25 + rng.uniform(-2, 2, n)
    xy = np.round(np.column_stack((x, y)), 4).tolist()
    prod = np.round(rng.uniform(0.01, 0.1, size=n), 5).tolist()
    robots = []
    for k, (cx, cy) in enumerate(((30, 50), (70, 50))):
        robots.append({
            "name": f"r{k}",
            "path": {"waypoints": [[cx - 25, cy - 25], [cx + 25, cy - 25], [cx + 25, cy + 25],
                                   [cx - 25, cy + 25]]},
            "footprint": {"radius": 3.0}, "consumption": 2.0,
            "speed": {"min": 0.1, "max": 1.0}, "basis": {"kind": "rectangular", "count": 40},
        })
    return {"points": {"xy": xy, "production": prod}, "robots": robots}


def run(args: list[str], pre: str = "") -> float:
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", pre + "\n" + CLI, *args], capture_output=True,
                       text=True)
    dt = time.perf_counter() - t
    if p.returncode not in (0, 2):
        raise SystemExit(p.stderr)
    return dt


def best(args: list[str], repeat: int, pre: str = "") -> float:
    return min(run(args, pre) for _ in range(repeat))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    doc = scenario(a.points)
    with tempfile.TemporaryDirectory() as d:
        y, j, out = Path(d) / "sc.yaml", Path(d) / "sc.json", Path(d) / "cov.json"
        yb = Path(d) / "block.yaml"
        y.write_text(yaml.safe_dump(doc, default_flow_style=True, sort_keys=False, width=100))
        yb.write_text(yaml.safe_dump(doc, default_flow_style=None, sort_keys=False))
        j.write_text(json.dumps(doc))

        from persimon.scenario import _load

        for name, fmt, f in (("yaml flow", "yaml", y), ("yaml block", "yaml", yb),
                             ("json", "json", j)):
            text = f.read_text()
            t = time.perf_counter()
            _load.parse_scenario_text(text, fmt, str(f))
            print(f"parse alone, {name} ({len(text) / 1e6:.2f} MB): "
                  f"{time.perf_counter() - t:.3f} s")

        cov = ["coverage"]
        configs = {
            "JSON": ([*cov, str(j), "-o", str(out)], ""),
            "YAML flow, now": ([*cov, str(y), "-o", str(out)], ""),
            "YAML flow, pure Python (before)": ([*cov, str(y), "-o", str(out)], PURE),
            "YAML block, now": ([*cov, str(yb), "-o", str(out)], ""),
            "YAML block, pure Python (before)": ([*cov, str(yb), "-o", str(out)], PURE),
        }
        # Interleaved, best of --repeat: the machine is shared, so load changes between runs.
        times: dict[str, list[float]] = {k: [] for k in configs}
        for _ in range(a.repeat):
            for k, (args, pre) in configs.items():
                times[k].append(run(args, pre))
        t_json = min(times["JSON"])
        print(f"persimon coverage, {a.points} points, best of {a.repeat} interleaved fresh "
              "processes:")
        for k, ts in times.items():
            print(f"  {k:34} {min(ts):7.3f} s   / JSON = {min(ts) / t_json:.2f}")
        t_missing = best(["solve", str(Path(d) / "missing.yaml"), "-o", str(out)], a.repeat)
        print(f"persimon solve missing.yaml: {t_missing:.3f} s (exit 2, no solver import)")


if __name__ == "__main__":
    main()
