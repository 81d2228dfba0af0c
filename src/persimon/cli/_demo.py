"""``persimon demo [--out DIR]``: the embedded scenario, solved, simulated, drawn and reported."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from persimon.cli._app import command
from persimon.errors import InputError

__all__ = ["demo_command"]


@command("demo")
def demo_command(
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Directory for every output file.")
    ] = Path("persimon-demo"),
    quick: Annotated[
        bool, typer.Option("--quick", help="Fewer animation frames, lower resolution.")
    ] = False,
    progress: Annotated[
        bool, typer.Option("--progress/--no-progress", help="Progress bar on stderr.")
    ] = True,
    synchronised: Annotated[
        bool,
        typer.Option("--synchronised/--no-synchronised",
                     help="Also plan the synchronised minmax schedule (one common period, "
                     "planned phases, conflict-free zones, at least a quarter of the optimal "
                     "margin) and add it as a third column of the summary and the report."),
    ] = True,
) -> None:
    """Run the demo: three robots with heterogeneous footprints over a production map with
    hot spots, solved for the maximum stability margin and simulated at the optimal and at
    constant maximum speed, and (unless --no-synchronised) planned as one synchronised
    schedule with the lowest peak; writes the scenario, solutions, simulations, figures,
    animation (GIF, MP4) and report.html into OUT and prints a summary."""
    from persimon._io import check_writable

    if out.exists() and not out.is_dir():
        msg = f"--out {out}: exists and is not a directory; give a directory to write into"
        raise InputError(msg)
    # The folder is created (with its parents) and checked before the long pipeline runs.
    check_writable(out, "--out folder")

    from rich.console import Console

    from persimon.demo import run_demo

    result = run_demo(out, quick=quick, progress=progress, synchronised=synchronised,
                      synchronised_time_limit=20.0 if quick else 60.0)
    Console(width=max(100, Console().width)).print(result.summary_table())
