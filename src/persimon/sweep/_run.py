"""Running a sweep: joblib (loky on one machine, Dask on a cluster), resumable CSV output."""

from __future__ import annotations

import contextlib
import csv
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from persimon.errors import InputError
from persimon.sweep._point import RESULT_COLUMNS, run_point
from persimon.sweep._spec import SweepSpec

__all__ = ["SweepReport", "read_rows", "run_sweep"]


@dataclass(frozen=True)
class SweepReport:
    """What :func:`run_sweep` did: points in the sweep, computed now, and already done."""

    total: int
    computed: int
    skipped: int
    output: Path


def columns(spec: SweepSpec) -> list[str]:
    """The table's columns: ``index``, ``key``, the parameters, then the results."""
    return ["index", "key", *spec.parameters, *RESULT_COLUMNS]


def read_rows(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """The rows of a results table (a torn last line of an interrupted run is dropped)."""
    p = Path(path)
    if not p.is_file():
        return []
    with p.open(newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        fields = reader.fieldnames or []
        return [r for r in reader
                if None not in r and all(v is not None for v in r.values())
                and len(r) == len(fields) and r.get("seconds")]


@contextlib.contextmanager
def _backend(dask: str | None) -> Iterator[None]:
    import joblib

    if dask is None:
        yield
        return
    from distributed import Client

    try:
        client = Client(dask, timeout=10)  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError) as e:
        msg = f"--dask {dask}: cannot reach the Dask scheduler ({' '.join(str(e).split())})"
        raise InputError(msg) from e
    try:
        with joblib.parallel_config(backend="dask"):
            yield
    finally:
        client.close()  # type: ignore[no-untyped-call]


def run_sweep(
    spec: SweepSpec,
    output: str | os.PathLike[str],
    *,
    jobs: int = 1,
    dask: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepReport:
    """Run every point of ``spec`` not already in ``output`` and write the table.

    Parameters
    ----------
    spec : SweepSpec
    output : path
        CSV table. Rows already there with the same index and key (the same inputs) are
        kept and not recomputed; each new row is appended and flushed as it finishes, so an
        interrupted sweep resumes where it stopped. At the end the table is rewritten in
        point order.
    jobs : int
        Parallel worker processes on this machine (joblib's ``loky`` backend; 1 runs in this
        process). Ignored with ``dask``.
    dask : str, optional
        Address of a ``dask.distributed`` scheduler (``tcp://host:8786``): the points run
        on its workers through joblib's Dask backend.
    progress : callable, optional
        Called with (done, total) after each row.
    """
    import joblib

    from persimon.scenario import load_scenario

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        msg = f"--jobs must be an integer >= 1 (got {jobs!r})"
        raise InputError(msg)
    out = Path(output)
    if out.suffix.lower() != ".csv":
        msg = f"--output {out}: the file name must end in .csv (got {out.suffix or 'none'!r})"
        raise InputError(msg)
    from persimon._io import check_writable

    check_writable(out.parent if str(out.parent) else ".", "output folder")
    scenario = load_scenario(spec.scenario_path)
    cols = columns(spec)
    old = read_rows(out)
    if old and list(old[0]) != cols:
        msg = (f"--output {out} holds a table with other columns ({', '.join(old[0])}); "
               "write to a new file or delete it")
        raise InputError(msg)
    keys = {p.index: p.key for p in spec.points}
    done = {int(r["index"]): r for r in old
            if r["index"].isdigit() and keys.get(int(r["index"])) == r["key"]}
    todo = [p for p in spec.points if p.index not in done]
    total = len(spec.points)
    settings = dict(spec.settings)
    # Connect first: an unreachable scheduler must leave the output untouched.
    with _backend(dask if todo else None):
        out.parent.mkdir(parents=True, exist_ok=True)
        # Rewrite what is kept (drops stale or torn rows), then append as rows arrive.
        with out.open("w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, cols)
            w.writeheader()
            w.writerows(done[i] for i in sorted(done))
        if progress is not None:
            progress(len(done), total)
        if todo:
            with out.open("a", newline="", encoding="utf-8") as f:
                w = csv.DictWriter(f, cols)
                n_jobs = -1 if dask else jobs
                tasks = (joblib.delayed(run_point)(scenario, p.index, p.key, p.values,
                                                   settings) for p in todo)
                runner = joblib.Parallel(n_jobs=n_jobs, return_as="generator_unordered")
                n = len(done)
                for row in runner(tasks):
                    done[int(row["index"])] = row
                    w.writerow(row)
                    f.flush()
                    n += 1
                    if progress is not None:
                        progress(n, total)
    tmp = out.with_name(out.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, cols)
        w.writeheader()
        w.writerows(done[i] for i in sorted(done))
    tmp.replace(out)
    return SweepReport(total, len(todo), total - len(todo), out)
