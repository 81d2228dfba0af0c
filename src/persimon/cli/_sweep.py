"""``persimon sweep`` and ``persimon plot-sweep``: parameter sweeps and their figure."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from persimon.cli._app import check_suffix, command

__all__ = ["plot_sweep_command", "sweep_command"]


@command("sweep")
def sweep_command(
    sweep: Annotated[Path, typer.Argument(help="Sweep file (.yaml): base scenario and a grid "
                                          "or seeded sample of parameters.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="Results table (.csv); rows "
                                         "already there for the same inputs are kept.")],
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Worker processes on this machine "
                                      "(joblib loky).")] = 1,
    dask: Annotated[str | None, typer.Option("--dask", help="Run on a dask.distributed "
                                             "scheduler, e.g. tcp://host:8786.")] = None,
    progress: Annotated[bool, typer.Option("--progress/--no-progress",
                                           help="Progress bar on stderr.")] = True,
) -> None:
    """Solve and simulate every point of a sweep into one CSV row each (resumable)."""
    from persimon.sweep import load_sweep, run_sweep

    check_suffix(output, (".csv",))
    if jobs < 1:
        from persimon.errors import InputError

        msg = f"--jobs must be an integer >= 1 (got {jobs})"
        raise InputError(msg)
    spec = load_sweep(sweep)
    try:
        if not progress:
            report = run_sweep(spec, output, jobs=jobs, dask=dask)
        else:
            from rich.console import Console
            from rich.progress import Progress

            with Progress(console=Console(file=sys.stderr), transient=False) as bar:
                task = bar.add_task("sweep", total=len(spec.points))

                def tick(done: int, total: int) -> None:
                    bar.update(task, completed=done, total=total)

                report = run_sweep(spec, output, jobs=jobs, dask=dask, progress=tick)
    except KeyboardInterrupt:
        from persimon.sweep import read_rows

        n = len(read_rows(output))
        print(f"persimon: interrupted: {n} finished rows kept in {output}; run the same "
              "command again to resume", file=sys.stderr)
        raise typer.Exit(130) from None
    print(f"{report.output}: {report.total} points, {report.computed} computed, "
          f"{report.skipped} already done")


@command("plot-sweep")
def plot_sweep_command(
    table: Annotated[Path, typer.Argument(help="Results table written by persimon sweep.")],
    x: Annotated[str, typer.Option("--x", help="Column on the x axis (a parameter).")],
    y: Annotated[str, typer.Option("--y", help="Column on the y axis (e.g. margin, peak).")],
    group: Annotated[str | None, typer.Option("--group", help="One line per value of this "
                                              "column.")] = None,
    output: Annotated[Path, typer.Option("--output", "-o", help="Image (.png, .svg, .pdf).")
                      ] = Path("sweep.png"),
) -> None:
    """Draw one column of a sweep table against another."""
    from persimon.sweep import read_rows
    from persimon.sweep._plot import plot_sweep

    check_suffix(output, (".png", ".svg", ".pdf"))
    from persimon.errors import InputError

    if not table.is_file():
        msg = f"{table}: no such results table"
        raise InputError(msg)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.add_subplot()
    plot_sweep(read_rows(table), x, y, group=group, ax=ax)
    fig.tight_layout()
    fig.savefig(output)
    print(f"wrote {output}")
