"""End to end from a YAML file: ``persimon solve`` against the naive baseline PROCESS, one run.

Issue 14 §2: "End to end, ``persimon solve`` on 10,000 points × 4 robots × 100 cells from YAML
≥ 20× faster than the naive baseline process". Both sides are fresh Python processes timed
from outside (wall clock, best of ``--repeat``, interleaved), reading the same YAML file:

* baseline: ``yaml.safe_load`` (PyYAML's pure-Python loader, what one writes first), coverage
  SAMPLED along each circle (``--samples`` per robot, membership by distance), a dense Φ and
  the margin LP of theory §4.1 through ``scipy.optimize.linprog`` (``bench_solve.baseline``);
* persimon: ``persimon solve SCEN -o sol.json`` (validate, exact coverage, LP, second stage,
  verification, writing the file).

The instance is ``bench_solve.make_instance`` (robots on overlapping circles, hot spots).

Beside them, in the same interleaved loop, the floor no ``persimon solve`` can go below: a
fresh process that only imports what the solve's own code needs (``numpy, highspy, yaml``:
the LPs are built without scipy.sparse, ``persimon._sparse``), the same plus the CLI's
framework (typer, and one of the pydantic adapters typer builds per option before any
command runs: that loads pydantic's model machinery), and HiGHS's own time in the solve
(``stats.lp_seconds`` of the written solution). Both floors are also timed with the exit
the ``persimon`` process has (``persimon.cli.entry``: the atexit handlers, then
``os._exit``, no interpreter teardown); the bound of the second row,
``baseline / (framework floor + HiGHS)``, is the best ratio the project's dependencies
allow (docs/performance.md). The import of ``scipy.sparse`` the solve no longer pays is
timed too (``numpy, scipy.sparse`` against ``numpy`` alone).

Before timing, persimon's package and this folder are byte-compiled (``compileall``), as
``pip install`` does for an installed package: with ``PYTHONDONTWRITEBYTECODE`` set (as on the
project machine) an editable install would otherwise recompile ~90 modules at every start
(~0.1 s), on both sides (the baseline imports persimon through ``bench_solve``).

    .venv/bin/python benchmarks/bench_cli_e2e.py --json benchmarks/results/cli_e2e.json --repeat 10
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import machine
from bench_solve import RADIUS, V_MAX, V_MIN, make_instance

BASELINE = r"""
import sys, json, numpy as np, yaml
sys.path.insert(0, {bench!r})
from bench_solve import baseline
doc = yaml.load(open({scen!r}), Loader=yaml.SafeLoader)  # pure-Python loader
xy = np.array(doc["points"]["xy"], dtype=float)
p = np.array(doc["points"]["production"], dtype=float)

class Circle:  # the baseline samples its own circles: no persimon geometry
    def __init__(self, c, r):
        self.c, self.r, self.length = np.array(c), r, 2 * np.pi * r
    def point_at(self, s):
        a = np.asarray(s) / self.r
        return self.c + self.r * np.column_stack((np.cos(a), np.sin(a)))

paths = [Circle(r["path"]["circle"]["center"], r["path"]["circle"]["radius"])
         for r in doc["robots"]]
speeds, margin = baseline(paths, xy, p, {count}, {samples})
json.dump({{"margin_lp": margin}}, open({out!r}, "w"))
"""


def write_scenario(path: Path, n_points: int, n_robots: int, count: int) -> None:
    paths, xy, p = make_instance(n_points, n_robots)
    # make_instance's circles (radius 3, polylines within 1 mm): centre = mean of the vertices.
    centres = [np.asarray(path.vertices).mean(axis=0) for path in paths]
    doc = {
        "points": {"xy": xy.round(6).tolist(), "production": p.round(8).tolist()},
        "robots": [
            {"name": f"r{r}",
             "path": {"circle": {"center": [round(float(c[0]), 9), round(float(c[1]), 9)],
                                 "radius": 3.0},
                      "tolerance": 1e-3},
             "footprint": {"radius": RADIUS}, "consumption": 1.0,
             "speed": {"min": V_MIN, "max": V_MAX},
             "basis": {"kind": "rectangular", "count": count}}
            for r, c in enumerate(centres)
        ],
    }
    path.write_text(yaml.safe_dump(doc, default_flow_style=None, sort_keys=False))


#: What the solve's own code cannot do without (the import floor), and the CLI's framework
#: on top, which every persimon command pays: typer, and the pydantic TypeAdapter it builds
#: for each option before the command runs (typer._adapters.try_build_adapter, which loads
#: pydantic's model machinery and its plugin loader). rich is not in it: typer draws with it
#: only for help and its own errors, and `solve` prints its table without it off a terminal.
FLOOR = "import numpy, highspy, yaml"
FRAMEWORK = (FLOOR + ", typer, typer._adapters, typer.models; "
             "typer._adapters.try_build_adapter(int, typer.models.OptionInfo())")
#: The floors with the exit the `persimon` process has (persimon.cli.entry): the atexit
#: handlers, then os._exit (no interpreter teardown, no final collection).
_EXIT = "; import atexit, os; atexit._run_exitfuncs(); os._exit(0)"
FLOOR_FROZEN = FLOOR + _EXIT
FRAMEWORK_FROZEN = FRAMEWORK + _EXIT
#: scipy.sparse on top of numpy (what the solve imported before it built its LPs itself).
NUMPY, SCIPY_SPARSE = "import numpy", "import numpy, scipy.sparse"


def byte_compile() -> None:
    """Write the bytecode caches of persimon and of this folder (what pip does on install)."""
    spec = importlib.util.find_spec("persimon")
    dirs = [*(spec.submodule_search_locations or [])] if spec else []
    subprocess.run([sys.executable, "-m", "compileall", "-q", *dirs,
                    str(Path(__file__).resolve().parent)], check=False, capture_output=True)


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--cells", type=int, default=100)
    ap.add_argument("--samples", type=int, default=2000, help="baseline samples per robot")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        scen = d / "scenario.yaml"
        write_scenario(scen, args.points, args.robots, args.cells)
        mb = scen.stat().st_size / 1e6
        script = d / "baseline.py"
        script.write_text(BASELINE.format(bench=str(Path(__file__).resolve().parent),
                                          scen=str(scen), count=args.cells,
                                          samples=args.samples, out=str(d / "base.json")))
        ours = [sys.executable, "-m", "persimon", "solve", str(scen), "-o", str(d / "s.json"),
                "--no-progress"]
        byte_compile()
        base_t, ours_t, lp_t, floor_t, frame_t, bare_t, frozen_t = [], [], [], [], [], [], []
        frame_frozen_t, numpy_t, sparse_t = [], [], []
        for _ in range(args.repeat):
            base_t.append(timed([sys.executable, str(script)]))
            ours_t.append(timed(ours))
            lp_t.append(json.loads((d / "s.json").read_text())["stats"]["lp_seconds"])
            floor_t.append(timed([sys.executable, "-c", FLOOR]))
            frozen_t.append(timed([sys.executable, "-c", FLOOR_FROZEN]))
            frame_t.append(timed([sys.executable, "-c", FRAMEWORK]))
            frame_frozen_t.append(timed([sys.executable, "-c", FRAMEWORK_FROZEN]))
            numpy_t.append(timed([sys.executable, "-c", NUMPY]))
            sparse_t.append(timed([sys.executable, "-c", SCIPY_SPARSE]))
            bare_t.append(timed([sys.executable, "-c", "pass"]))
        sol = json.loads((d / "s.json").read_text())
        base_lp = json.loads((d / "base.json").read_text())["margin_lp"]
    b, o = min(base_t), min(ours_t)
    frame, lp, bare = min(frame_t), min(lp_t), min(bare_t)
    frozen, frame_frozen = min(frozen_t), min(frame_frozen_t)
    sparse_cost = min(sparse_t) - min(numpy_t)
    what = (f"end to end from YAML ({mb:.1f} MB), {args.points:,} points × {args.robots} robots "
            f"× {args.cells} cells, fresh processes (`bench_cli_e2e.py`); target ≥ 20×")
    row = {
        "benchmark": what,
        "baseline": (f"PyYAML pure-Python load + sampled coverage + dense `linprog`: {b:.2f} s "
                     f"(its LP's margin {base_lp:.4g} on sampled coverage)"),
        "persimon": (f"**`persimon solve`: {o:.2f} s** (exact coverage, second stage, "
                     f"verification, file written), margin {sol['stability_margin']:.4g}"),
        "ratio": f"{b / o:.1f}×",
    }
    bound = {
        "benchmark": ("same run, the floor: a fresh process importing what the solve needs "
                      "(numpy, highspy, PyYAML) and the CLI's framework (typer and the pydantic "
                      "adapter it builds per option), and HiGHS's own time in the solve "
                      "(`stats.lp_seconds`)"),
        "baseline": f"{b:.2f} s (as above)",
        "persimon": (f"imports {frame:.2f} s, **{frame_frozen:.2f} s** with persimon's exit "
                     f"(atexit handlers, then `os._exit`; numpy, highspy, PyYAML alone "
                     f"{frozen:.2f} s, interpreter "
                     f"{bare:.3f} s; scipy.sparse, no longer imported: +{sparse_cost:.2f} s); "
                     f"+ HiGHS {lp:.2f} s = **{frame_frozen + lp:.2f} s**"),
        "ratio": (f"≤ {b / (frame_frozen + lp):.1f}× (≤ {b / frame_frozen:.0f}× if the LP took "
                  f"no time)"),
    }
    print(f"{what}\n  baseline {base_t} s\n  persimon {ours_t} s\n  ratio {b / o:.1f}x\n"
          f"  floor ({FLOOR}) {floor_t} s\n  floor, persimon's exit {frozen_t} s\n"
          f"  + framework {frame_t} s\n  + framework, persimon's exit {frame_frozen_t} s"
          f"\n  numpy {numpy_t} s, numpy + scipy.sparse {sparse_t} s\n"
          f"  python -c pass {bare_t} s\n  HiGHS in the solve {lp_t} s\n"
          f"  best ratio the floor allows: {b / (frame_frozen + lp):.1f}x with the LP, "
          f"{b / frame_frozen:.1f}x without")
    if args.json:
        Path(args.json).write_text(json.dumps(
            {"benchmark": "cli_e2e", "machine": machine(), "date": machine()["date"],
             "rows": [row, bound],
             "seconds": {"baseline": base_t, "persimon": ours_t, "floor": floor_t,
                         "floor_frozen": frozen_t, "framework": frame_t,
                         "framework_frozen": frame_frozen_t, "numpy": numpy_t,
                         "numpy_scipy_sparse": sparse_t, "python": bare_t, "lp": lp_t}},
            indent=1) + "\n")


if __name__ == "__main__":
    main()
