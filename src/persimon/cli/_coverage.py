"""``persimon coverage SCENARIO -o FILE``: the exact coverage arcs of every robot."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from persimon._io import write_json
from persimon.cli._app import check_suffix, command
from persimon.cli._checks import check_inputs, check_outputs, scenario_fields

__all__ = ["coverage", "coverage_document"]


def coverage_document(scenario: Any) -> dict[str, Any]:
    """``{"robots": [{"name", "path_length", "arcs": [[[a, b], ...] per point]}]}``.

    Arcs follow the ``CoverageArcs`` convention: ``0 <= a < L`` and ``a < b <= a + L``; a
    wrap-around arc has ``b > L``.
    """
    robots = []
    for robot, arcs in zip(scenario.robots, scenario.coverage(), strict=True):
        indptr = np.asarray(arcs.indptr)
        start = np.asarray(arcs.start).tolist()
        end = np.asarray(arcs.end).tolist()
        per_point = [
            [[start[k], end[k]] for k in range(int(indptr[i]), int(indptr[i + 1]))]
            for i in range(indptr.size - 1)
        ]
        robots.append(
            {"name": robot.name, "path_length": float(robot.path.length), "arcs": per_point}
        )
    return {"robots": robots}


@command("coverage")
def coverage(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (.yaml, .yml, .toml, .json).")],
    output: Annotated[
        Path, typer.Option("--output", "-o", help="Where to write the coverage arcs (JSON).")
    ],
) -> None:
    """Compute the exact coverage arcs F_r(q) of every robot and point, and write them as JSON.

    Exit status 2 for an invalid scenario, 3 if some point can never be kept bounded (a point
    with production that no robot covers, or whose covering consumption is not above its
    production). Nothing is written on error.
    """
    check_suffix(output, (".json",))
    check_inputs({"scenario file": scenario})
    check_outputs({"--output": output}, {"scenario file": scenario})

    from rich.console import Console
    from rich.table import Table

    from persimon.scenario import check_coverable, load_scenario

    sc = load_scenario(scenario)
    with scenario_fields(scenario):
        check_coverable(sc)
        doc = coverage_document(sc)
    # Compact JSON: one arc list per point and robot grows quickly with the number of points.
    write_json(output, doc, indent=None, what="coverage file")

    table = Table(title=f"coverage of {len(sc.points)} points → {output}")
    table.add_column("robot")
    table.add_column("path length (m)", justify="right")
    table.add_column("points covered", justify="right")
    table.add_column("arcs per covered point (mean)", justify="right")
    for robot, arcs in zip(sc.robots, sc.coverage(), strict=True):
        counts = np.asarray(arcs.counts())
        covered = int(np.count_nonzero(counts))
        mean = f"{counts[counts > 0].mean():.2f}" if covered else "-"
        table.add_row(robot.name, f"{robot.path.length:.3f}", f"{covered}/{counts.size}", mean)
    Console().print(table)
