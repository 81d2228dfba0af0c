"""``persimon plan-paths SCENARIO --robots N -o planned.yaml``: propose one path per robot."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from persimon.cli._app import check_suffix, command

__all__ = ["plan_paths_command", "read_document"]


def read_document(path: Path) -> Any:
    """The scenario file as plain data (robots may lack ``path`` here), with the loader's
    own parser and error messages."""
    from persimon.errors import ScenarioError
    from persimon.scenario._load import SUFFIXES, parse_scenario_text

    fmt = SUFFIXES.get(path.suffix.lower())
    if fmt is None:
        msg = (
            f"{path}: unsupported scenario file suffix {path.suffix or '(none)'!r} "
            "(expected .yaml, .yml, .toml or .json)"
        )
        raise ScenarioError(msg)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        msg = f"cannot read scenario file {path}: {e}"
        raise ScenarioError(msg) from e
    doc = parse_scenario_text(text, fmt, str(path))
    if not isinstance(doc, dict):
        msg = f"{path}: a scenario must be a mapping with points and robots"
        raise ScenarioError(msg)
    return doc


@command("plan-paths")
def plan_paths_command(
    scenario: Annotated[Path, typer.Argument(
        help="Scenario file; its robots' path (and start) may be omitted.")],
    robots: Annotated[int, typer.Option("--robots", "-n", help="Number of robots.")],
    output: Annotated[Path, typer.Option(
        "--output", "-o", help="Complete scenario to write (.yaml or .yml).")],
    style: Annotated[str, typer.Option(
        "--style", help="loop (a TSP tour through footprint-sized cells) or lanes "
        "(boustrophedon lanes joined into one loop).")] = "loop",
    seed: Annotated[int, typer.Option("--seed", help="Seed of the partition and tours.")] = 0,
    improve: Annotated[int, typer.Option(
        "--improve", help="Budget of waypoint moves towards binding points (one margin LP "
        "each); moves that do not raise the margin are undone.", min=0)] = 0,
) -> None:
    """Propose one closed path per robot from the points, their production and the robots'
    footprints, consumption and speed limits; write a complete scenario and print the
    stability margin it reaches.

    The points are split among the robots (production-weighted, balanced by each robot's
    capacity c ρ²); each part gets a closed tour, smoothed into a spline when the robot has
    a lateral-acceleration limit, and repaired until every point is covered. Crossings
    between paths are reported with their collision zones. Exit status 2 for invalid input,
    3 when some point cannot be covered; nothing is written on error.
    """
    import yaml
    from rich.console import Console
    from rich.table import Table

    from persimon._io import atomic_write
    from persimon.planning import plan_paths

    check_suffix(output, (".yaml", ".yml"))
    from persimon.cli._checks import check_inputs, check_outputs

    check_inputs({"scenario file": scenario})
    check_outputs({"--output": output}, {"scenario file": scenario})
    doc = read_document(scenario)
    res = plan_paths(doc, robots, style=style, seed=seed, improve=improve,
                     base_dir=scenario.parent)
    text = yaml.safe_dump(res.document, sort_keys=False)

    def write(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    atomic_write(output, write)
    table = Table(title=f"planned paths ({style}) → {output}")
    for col in ("robot", "points", "path length (m)", "vertices"):
        table.add_column(col, justify="left" if col == "robot" else "right")
    for k, r in enumerate(res.scenario.robots):
        table.add_row(r.name, str(int((res.part == k).sum())), f"{r.length:.2f}",
                      str(len(r.path.vertices)))
    console = Console()
    console.print(table)
    for note in res.notes:
        console.print(f"note: {note}")
    if res.zones:
        for z in res.zones:
            members = ", ".join(f"{m.name} {m.entry:.2f}..{m.exit:.2f} m" for m in z.members)
            console.print(f"crossing: zone {z.id}: {members}")
    else:
        console.print("no crossings: the paths share no collision zone")
    if len(res.history) > 1:
        console.print(f"improvement: margin {res.history[0]:.6g} → {res.history[-1]:.6g} "
                      f"in {len(res.history) - 1} accepted moves")
    console.print(f"stability margin {res.margin:.6g} field units/s")
