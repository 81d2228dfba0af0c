"""Regenerate the README's performance table from the benchmarks' JSON output.

Every benchmark run with ``--json benchmarks/results/NAME.json`` leaves its figures there; this
script turns them into the table between ``<!-- perf-table:start -->`` and
``<!-- perf-table:end -->`` in README.md, naming the machine and the date of each file.

    .venv/bin/python benchmarks/bench_solve_aligned.py --json benchmarks/results/solve_aligned.json
    .venv/bin/python benchmarks/bench_sim.py --json benchmarks/results/sim.json
    .venv/bin/python benchmarks/bench_scale.py --json benchmarks/results/scale.json
    .venv/bin/python scripts/make_perf_table.py            # rewrite README.md
    .venv/bin/python scripts/make_perf_table.py --check    # exit 1 if README.md is stale

Every row comes from a benchmark's own output; none is typed by hand. A results file may also
carry ready rows (``{"rows": [{"benchmark", "baseline", "persimon", "ratio"}]}``).

    .venv/bin/python benchmarks/bench_coverage.py --json benchmarks/results/coverage.json
    .venv/bin/python benchmarks/bench_solve.py --table --json benchmarks/results/solve.json
    .venv/bin/python benchmarks/bench_minmax_aligned.py \
        --json benchmarks/results/minmax_aligned.json
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
START, END = "<!-- perf-table:start -->", "<!-- perf-table:end -->"

Row = tuple[str, str, str, str]


def _s(x: float) -> str:
    return f"{x:.2f} s" if x >= 0.1 else f"{x * 1000:.0f} ms"


def _solve_aligned(doc: dict[str, Any]) -> list[Row]:
    rows = []
    for r in doc["results"]:
        what = (f"aligned-basis margin LP, {r['n']:,} points × {r['robots']} robots "
                f"({sum(r['cells']):,} cells) (`bench_solve_aligned.py`)")
        new = f"**{_s(r['prefix_s'])}** (prefix-time rows), margin {r['prefix_margin']:.6g}"
        if "classic_s" in r:
            old = f"Φ rows: {_s(r['classic_s'])} (optima differ by {r['agreement']:.1g})"
            rows.append((what, old, new, f"{r['ratio']:.0f}×"))
        else:
            rows.append((what, "– (Φ rows not run at this size)", new, "–"))
    return rows


def _sim(doc: dict[str, Any]) -> list[Row]:
    rows = []
    f = doc.get("exact_vs_fixed")
    if f:
        what = (f"exact simulation, {f['points']:,} points × 3 robots × 20 laps (`bench_sim.py`)"
                f": every point's peak within 0.1%")
        rows.append((what, f"fixed-step Euler needs dt = {f['b_dt'] * 1000:.2g} ms: "
                           f"{_s(f['b_s'])}",
                     f"**{_s(f['exact_s'])}** (exact, no step)", f"{f['b_s'] / f['exact_s']:.0f}×"))
        rows.append(("same, only the overall peak field within 0.1%",
                     f"fixed-step at dt = {f['a_dt']:.2g} s: {_s(f['a_s'])} (but one point's "
                     f"peak is off by {100 * f['a_worst_point_error']:.0f}%)",
                     f"**{_s(f['exact_s'])}**", f"{f['a_s'] / f['exact_s']:.0f}×"))
    r = doc["event_rate"]
    a, b = r["numba"], r["numpy"]
    what = (f"event rate, {r['points']:,} points × 3 robots × 20 laps, "
            f"{r['events'] / 1e6:.2f} M point-events, library `simulate_arrays`, coverage "
            f"cached (`bench_sim.py --rate-only`); target ≥ 2·10⁷/s")
    rows += [
        (what, f"numpy scan: {b['events_per_s'] / 1e6:.1f} M events/s ({_s(b['wall_s'])} wall, "
               f"{_s(b['cpu_s'])} CPU)",
         f"**{a['events_per_s'] / 1e6:.1f} M events/s** ({_s(a['wall_s'])} wall, "
         f"{_s(a['cpu_s'])} CPU), max difference {r['max_diff']:.0e}",
         f"{r['speedup_wall']:.0f}×"),
    ]
    # first_s is the whole first call of the process (an empty horizon, where numba loads).
    first = f"{_s(a['first_s'])} for the first call in the process, where numba loads"
    setup = (f"**{_s(a['outside_kernel_s'])}** outside the compiled chunks; empty horizon "
             f"{_s(a['setup_s'])} ({first})"
             if a.get("outside_kernel_s") is not None else f"**{_s(a['setup_s'])}** ({first})")
    rows.append(("simulation fixed setup, same run", f"numpy, empty horizon: {_s(b['setup_s'])}",
                 setup, "–"))
    return rows


def _coverage(doc: dict[str, Any]) -> list[Row]:
    what = (f"coverage, {doc['points']:,} points × {doc['robots']} robots × "
            f"{doc['vertices']:,}-vertex paths (`bench_coverage.py`)")
    kind = "compiled kernel" if doc["compiled"] else "numpy path"
    # Files from before issue 14's grid were measured with the KD-tree candidates.
    numpy_kind = {"grid": "grid", "KD-tree": "KD-tree"}[doc.get("candidates", "KD-tree")]
    return [
        (what, f"naive all-pairs quadratic: {_s(doc['naive_s'])} (scaled from "
               f"{doc['naive_subsample']:,} points)",
         f"**{_s(doc['fast_s'])}** ({kind}); numpy {numpy_kind} path {_s(doc['numpy_s'])}, same "
         f"arcs bit for bit", f"{doc['naive_s'] / doc['fast_s']:.0f}×"),
    ]


def _solve(doc: dict[str, Any]) -> list[Row]:
    c = doc["compare"]
    rows = [(f"margin LP, {c['n']:,} points × {c['robots']} robots × {c['cells']} cells "
             f"(`bench_solve.py --table`)",
             f"sampled coverage + dense + `scipy.optimize.linprog`: {_s(c['baseline_s'])}, "
             f"exact margin {c['baseline_exact_margin']:.4g}",
             f"**{_s(c['persimon_s'])}** (coverage {_s(c['coverage_s'])}), margin "
             f"{c['persimon_margin']:.4g}", f"{c['ratio']:.0f}×")]
    for r in doc["alone"]:
        rg = " (row generation)" if r["rows_used"] < r["rows_distinct"] else ""
        rows.append((f"margin LP, {r['n']:,} points × {r['robots']} robots × {r['cells']} "
                     f"cells{rg}", "–",
                     f"**{_s(r['persimon_s'])}** with coverage (LP {_s(r['lp_s'])}; "
                     f"{r['rows_used']:,} of {r['rows_distinct']:,} rows)", "–"))
    return rows


def _minmax_aligned(doc: dict[str, Any]) -> list[Row]:
    rows = []
    for r in doc["results"]:
        what = (f"aligned-basis minmax LP (first stage), {r['n']:,} points × 1 robot "
                f"({r['cells']:,} cells) (`bench_minmax_aligned.py`)")
        new = (f"**{_s(r['prefix_s'])}** (prefix-time rows), peak {r['prefix_peak']:.6g}")
        if "dense_s" in r:
            old = f"dense window rows: {_s(r['dense_s'])} (optima differ by {r['agreement']:.0e})"
            rows.append((what, old, new, f"{r['ratio']:.0f}×"))
        else:
            rows.append((what, "– (dense rows not run at this size)", new, "–"))
    return rows


def _scale(doc: dict[str, Any]) -> list[Row]:
    rows = []
    for r in doc["results"]:
        if r.get("arrays", r.get("csv_mb") == 0):
            src, stages = "from arrays, coverage in blocks of 10⁶ points", ""
        else:
            src, stages = "from CSV", "load + "
        stages += " + ".join(r["stages"])
        what = (f"end to end, {r['n']:,} points × 4 robots × {r['cells']} cells {src}: "
                f"{stages} (`bench_scale.py`)")
        if r["returncode"] != 0:
            why = (f"killed by the watchdog at {r['killed_at_kb'] / 2**20:.1f} GB"
                   if r.get("killed_at_kb") else f"failed (status {r['returncode']})")
            rows.append((what, "–", why, "–"))
            continue
        cpu = r["user_s"] + r["system_s"]
        # Stage wall seconds with the CPU seconds of the stage (process_time is cumulative).
        done, before = [], 0.0
        for k in ("load", "coverage", "solve", "simulate"):
            if r.get(k + "_s") is not None:
                cpu_k = r[k + "_cpu_s"] - before
                before = r[k + "_cpu_s"]
                done.append(f"{k} {r[k + '_s']:.1f} ({cpu_k:.1f} CPU)")
        parts = ", ".join(done)
        target = ("targets: ≤ 2 GB, ≤ 40 s wall" if r["n"] <= 2_000_000
                  else "target: runs on this machine")
        rows.append((what, target,
                     f"**{r['max_rss_kb'] / 2**20:.2f} GiB peak RSS, {r['wall_s']:.1f} s wall "
                     f"({cpu:.1f} s CPU)**; {parts} s", "–"))
    return rows


def _rows(doc: dict[str, Any]) -> list[Row]:
    return [(r["benchmark"], r["baseline"], r["persimon"], r["ratio"]) for r in doc["rows"]]


KINDS: dict[str, Callable[[dict[str, Any]], list[Row]]] = {
    "coverage": _coverage,
    "solve": _solve,
    "solve_aligned": _solve_aligned,
    "minmax_aligned": _minmax_aligned,
    "sim": _sim,
    "scale": _scale,
}
#: Table order (files of other kinds follow, by name).
ORDER = ("coverage", "solve", "solve_aligned", "minmax_aligned", "sim", "scale")


def _machine(doc: dict[str, Any]) -> str:
    m = doc.get("machine", {})
    if isinstance(m, str):
        return m
    cpu = m.get("cpu") or m.get("processor") or ""
    load = f", load {m['load_1min']:.1f}" if "load_1min" in m else ""
    return f"{m.get('platform', '?')}, {m.get('cpus', '?')} CPUs{(', ' + cpu) if cpu else ''}{load}"


def table(results: Path = RESULTS) -> str:
    """The markdown block: a line per results file (machine, date), then the table."""
    def rank(f: Path) -> tuple[int, str]:
        kind = json.loads(f.read_text(encoding="utf-8")).get("benchmark", f.stem)
        return (ORDER.index(kind) if kind in ORDER else len(ORDER), f.name)

    files = sorted(results.glob("*.json"), key=rank)
    lines = ["| benchmark | baseline | persimon | ratio |", "|---|---|---|---|"]
    sources = []
    for f in files:
        doc = json.loads(f.read_text(encoding="utf-8"))
        kind = doc.get("benchmark", f.stem)
        rows = _rows(doc) if "rows" in doc else KINDS[kind](doc)
        lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
        when = doc.get("date") or dt.datetime.fromtimestamp(f.stat().st_mtime, dt.UTC).date()
        sources.append(f"`{f.relative_to(ROOT)}` ({when}; {_machine(doc)})")
    head = ("Generated by `scripts/make_perf_table.py` from " + "; ".join(sources) + ".")
    return "\n".join([head, "", *lines])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check that README.md is current")
    args = ap.parse_args()
    readme = ROOT / "README.md"
    text = readme.read_text(encoding="utf-8")
    if START not in text or END not in text:
        print(f"README.md has no {START} ... {END} block", file=sys.stderr)
        return 2
    before, rest = text.split(START, 1)
    _, after = rest.split(END, 1)
    new = f"{before}{START}\n{table()}\n{END}{after}"
    if args.check:
        return 0 if new == text else 1
    readme.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
