"""The README's performance table is the one scripts/make_perf_table.py makes from the results."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _script():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("make_perf_table", ROOT / "scripts" /
                                                  "make_perf_table.py")
    assert spec is not None
    assert spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_readme_table_is_regenerated_from_the_benchmark_results() -> None:
    mod = _script()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split(mod.START, 1)[1].split(mod.END, 1)[0]
    assert block.strip() == mod.table().strip()


def test_every_results_file_names_its_machine_and_gives_rows() -> None:
    mod = _script()
    text = mod.table()
    for f in sorted((ROOT / "benchmarks" / "results").glob("*.json")):
        assert f"`benchmarks/results/{f.name}`" in text
    rows = [ln for ln in text.splitlines() if ln.startswith("| ") and "---" not in ln]
    assert len(rows) > 1
    assert all(ln.count(" | ") == 3 for ln in rows)  # four cells, no stray "|" inside one
