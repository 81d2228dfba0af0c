"""Start-up of the CLI: fresh-process wall times of a few commands beside the import floor.

Run:  .venv/bin/python benchmarks/bench_startup.py [--repeat 5] [--json /tmp/startup.json]

On the scenario of ``bench_cli_e2e.py`` (10,000 points × 4 robots × 100 cells from YAML), every
command below runs as a fresh process, interleaved with the others, best of ``--repeat``:

* the floor: ``python -c pass``; a process importing only what a solve needs (numpy,
  highspy, PyYAML: no scipy.sparse since the LPs are built with ``persimon._sparse``), also
  with persimon's exit (``gc.freeze()`` first); the same plus the CLI's framework (pydantic,
  typer, rich);
* ``persimon --help``, ``persimon solve missing.yaml`` (refused before any heavy import),
  ``persimon coverage``, ``persimon solve`` and ``persimon solve --then none``.

Then ``python -X importtime -m persimon solve`` (best of 3 per module): the import time of the
solve by top-level package, and which of scipy's heavy subpackages it loaded (none of
scipy.sparse, scipy.spatial, scipy.interpolate, scipy.optimize, scipy.linalg is needed; see
docs/performance.md). As in ``bench_cli_e2e.py``, persimon is byte-compiled first. Its JSON
is not a README table row (the end-to-end row and its floor come from ``bench_cli_e2e.py``):
write it outside ``benchmarks/results/``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import machine
from bench_cli_e2e import FLOOR, FLOOR_FROZEN, FRAMEWORK, byte_compile, write_scenario

HEAVY = ("scipy.sparse", "scipy.spatial", "scipy.interpolate", "scipy.optimize", "scipy.linalg",
         "scipy.special", "matplotlib", "numba", "shapely")


def _wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, capture_output=True, text=True, check=False)
    return time.perf_counter() - t0


def _importtime(cmd: list[str], runs: int = 3) -> dict[str, int]:
    """Self import time in µs per module, the least over ``runs`` processes."""
    best: dict[str, int] = {}
    for _ in range(runs):
        err = subprocess.run([sys.executable, "-X", "importtime", *cmd], capture_output=True,
                             text=True, check=False).stderr
        for line in err.splitlines():
            if not line.startswith("import time:") or "self [us]" in line:
                continue
            self_us, _, name = line.split(":", 1)[1].split("|")
            key = name.strip()
            best[key] = min(best.get(key, 1 << 62), int(self_us))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        scen = d / "e2e.yaml"
        write_scenario(scen, 10_000, 4, 100)
        cmds = {
            "python -c pass": [py, "-c", "pass"],
            "import floor (numpy, highspy, yaml)": [py, "-c", FLOOR],
            "import floor, exit after gc.freeze()": [py, "-c", FLOOR_FROZEN],
            "floor + pydantic, typer, rich": [py, "-c", FRAMEWORK],
            "persimon --help": [py, "-m", "persimon", "--help"],
            "persimon solve missing.yaml": [py, "-m", "persimon", "solve", str(d / "no.yaml"),
                                            "-o", str(d / "x.json")],
            "persimon coverage": [py, "-m", "persimon", "coverage", str(scen), "-o",
                                  str(d / "c.json")],
            "persimon solve": [py, "-m", "persimon", "solve", str(scen), "-o", str(d / "s.json")],
            "persimon solve --then none": [py, "-m", "persimon", "solve", str(scen), "-o",
                                           str(d / "n.json"), "--then", "none"],
        }
        byte_compile()
        times: dict[str, list[float]] = {k: [] for k in cmds}
        for _ in range(args.repeat):
            for k, c in cmds.items():
                times[k].append(_wall(c))
        lp = json.loads((d / "s.json").read_text())["stats"]["lp_seconds"]
        mods = _importtime(["-m", "persimon", "solve", str(scen), "-o", str(d / "t.json")])
    best = {k: min(v) for k, v in times.items()}
    by_pkg: dict[str, int] = defaultdict(int)
    for name, us in mods.items():
        by_pkg[name.split(".")[0]] += us
    heavy = {m: m in mods for m in HEAVY}
    print(f"fresh processes, best of {args.repeat} (s):")
    for k, v in best.items():
        print(f"  {v:6.3f}  {k}")
    print(f"  HiGHS inside `persimon solve`: {lp:.3f} s")
    print("import time of `persimon solve` by top-level package (self, ms; best of 3):")
    for name, us in sorted(by_pkg.items(), key=lambda kv: -kv[1])[:12]:
        print(f"  {us / 1000:7.1f}  {name}")
    print("  heavy modules loaded: " + ", ".join(f"{m} {'yes' if v else 'no'}"
                                                   for m, v in heavy.items()))
    if args.json:
        Path(args.json).write_text(json.dumps(
            {"benchmark": "startup", "machine": machine(), "seconds": times, "best": best,
             "lp_seconds": lp, "import_ms_by_package": {k: v / 1000 for k, v in by_pkg.items()},
             "heavy_loaded": heavy}, indent=1) + "\n")


if __name__ == "__main__":
    main()
