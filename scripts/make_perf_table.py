"""Regenerate the README's performance table from the benchmarks' JSON output.

Every benchmark run with ``--json benchmarks/results/NAME.json`` leaves its figures there; this
script turns them into the table between ``<!-- perf-table:start -->`` and
``<!-- perf-table:end -->`` in README.md, naming the machine and the date of each file.

    .venv/bin/python benchmarks/bench_solve_aligned.py --json benchmarks/results/solve_aligned.json
    .venv/bin/python benchmarks/bench_sim.py --rate-only --json benchmarks/results/sim.json
    .venv/bin/python benchmarks/bench_scale.py --json benchmarks/results/scale.json
    .venv/bin/python scripts/make_perf_table.py            # rewrite README.md
    .venv/bin/python scripts/make_perf_table.py --check    # exit 1 if README.md is stale

A results file may also carry ready rows (``{"rows": [{"benchmark", "baseline", "persimon",
"ratio"}]}``), for benchmarks that report that way (``legacy.json`` holds the figures of the
benchmarks that do not write JSON yet, from their last recorded run).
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
    r = doc["event_rate"]
    a, b = r["numba"], r["numpy"]
    what = (f"event rate, {r['points']:,} points × 3 robots × 20 laps, "
            f"{r['events'] / 1e6:.2f} M point-events (`bench_sim.py --rate-only`)")
    return [
        (what, f"numpy scan: {b['events_per_cpu_s'] / 1e6:.1f} M events/CPU-s "
               f"({_s(b['cpu_s'])} CPU)",
         f"**{a['events_per_cpu_s'] / 1e6:.1f} M events/CPU-s** ({_s(a['cpu_s'])} CPU, "
         f"{_s(a['wall_s'])} wall), max difference {r['max_diff']:.0e}",
         f"{r['speedup_cpu']:.1f}×"),
        ("simulation fixed setup, same run (empty horizon)", f"numpy: {_s(b['setup_s'])}",
         f"**{_s(a['setup_s'])}** (+{_s(a['first_s'])} on the first call: numba loads)",
         f"{b['setup_s'] / a['setup_s']:.0f}×"),
    ]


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
        parts = ", ".join(f"{k} {r[k + '_s']:.1f}" for k in ("load", "coverage", "solve",
                                                                "simulate") if k + "_s" in r)
        target = "targets: ≤ 2 GB, ≤ 40 s" if r["n"] <= 2_000_000 else "target: fits (≤ 8 GB)"
        rows.append((what, target,
                     f"**{r['max_rss_kb'] / 2**20:.2f} GiB peak RSS, {r['wall_s']:.1f} s wall "
                     f"({cpu:.1f} s CPU)**; {parts} s", "–"))
    return rows


def _rows(doc: dict[str, Any]) -> list[Row]:
    return [(r["benchmark"], r["baseline"], r["persimon"], r["ratio"]) for r in doc["rows"]]


KINDS: dict[str, Callable[[dict[str, Any]], list[Row]]] = {
    "solve_aligned": _solve_aligned,
    "sim": _sim,
    "scale": _scale,
}


def _machine(doc: dict[str, Any]) -> str:
    m = doc.get("machine", {})
    if isinstance(m, str):
        return m
    cpu = m.get("cpu") or m.get("processor") or ""
    load = f", load {m['load_1min']:.1f}" if "load_1min" in m else ""
    return f"{m.get('platform', '?')}, {m.get('cpus', '?')} CPUs{(', ' + cpu) if cpu else ''}{load}"


def table(results: Path = RESULTS) -> str:
    """The markdown block: a line per results file (machine, date), then the table."""
    files = sorted(results.glob("*.json"))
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
