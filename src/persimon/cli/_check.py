"""``persimon check SCENARIO``: a design check before solving (exit 0 all well, 3 otherwise)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from persimon.cli._app import check_suffix, command

__all__ = ["check_command", "path_tolerances"]


def path_tolerances(path: Path) -> dict[str, float]:
    """Each robot's ``path.tolerance`` as written in the scenario file (default 1e-3 m)."""
    from persimon.scenario._load import SUFFIXES, parse_scenario_text

    fmt = SUFFIXES.get(path.suffix.lower(), "yaml")
    doc: Any = parse_scenario_text(path.read_text(encoding="utf-8-sig"), fmt, str(path))
    out = {}
    for r in doc.get("robots", []) if isinstance(doc, dict) else []:
        if isinstance(r, dict) and isinstance(r.get("path"), dict):
            out[str(r.get("name"))] = float(r["path"].get("tolerance", 1e-3))
    return out


@command("check")
def check_command(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (.yaml, .yml, .toml, .json).")],
    plot: Annotated[Path | None, typer.Option(
        "--plot", help="Also draw the map with the uncovered points (red ×) to this image "
        "(.png, .svg or .pdf).")] = None,
) -> None:
    """Check a scenario before solving: uncovered points, points no controller can
    stabilise even at its slowest, the share of each path inside collision zones and the
    worst-case waiting it implies, robots starting inside a zone, cells shorter than the
    braking distance and paths farther from their curve than their tolerance.

    Prints one table. Exit status 0 when every row passes, 3 (with the same table) when one
    fails, 2 for an invalid scenario. Nothing is written except the --plot image.
    """
    from rich.console import Console
    from rich.table import Table

    from persimon.planning import check_design
    from persimon.scenario import load_scenario

    if plot is not None:
        check_suffix(plot, (".png", ".svg", ".pdf"), "--plot")
    sc = load_scenario(scenario)
    result = check_design(sc, path_tolerances(scenario))
    table = Table(title=f"design check of {scenario}: {len(sc.points)} points, "
                        f"{len(sc.robots)} robots")
    table.add_column("check")
    table.add_column("result")
    table.add_column("detail", overflow="fold")
    for item in result.items:
        status = "FAIL" if not item.ok else "warn" if item.warn else "ok"
        table.add_row(item.name, status, item.detail)
    Console(width=max(100, Console().width)).print(table)
    if plot is not None:
        from persimon.cli._visual import _save_figure
        from persimon.plotting import plot_scenario

        fig = plot_scenario(sc, uncovered=result.uncovered).ax.figure
        _save_figure(fig, plot, 100.0)
        typer.echo(f"wrote {plot}")
    if not result.ok:
        raise typer.Exit(3)
