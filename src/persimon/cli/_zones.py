"""``persimon zones SCENARIO -o FILE``: the collision zones of a team, as JSON."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from persimon._io import write_json
from persimon.cli._app import check_suffix, command
from persimon.cli._checks import check_inputs, check_outputs
from persimon.errors import InputError

__all__ = ["zones_command", "zones_document"]


def zones_document(scenario: Any, solution: Any = None, policy: str = "fcfs"
                   ) -> dict[str, Any]:
    """The zone file of ``docs/avoidance.md``; with a solution, also its guarantee.

    With ``solution`` the document gains ``"guarantee": {"policy", "margin", "nominal_margin",
    "waiting_per_lap": {name: s}}`` (worst-case waiting per lap and the margin that
    survives it).
    """
    from persimon.avoidance import clearances, find_zones, guaranteed_margin, zones_to_json

    zones = find_zones(scenario)
    doc = zones_to_json(zones, clearance=clearances(scenario))
    if solution is not None:
        from persimon.avoidance import margin_with_waiting

        profiles = {r.name: r.profile for r in solution.robots}
        margin, waiting = guaranteed_margin(scenario, profiles, policy, zones=zones)
        doc["guarantee"] = {
            "policy": policy,
            "margin": margin,
            "nominal_margin": margin_with_waiting(scenario, profiles, {}),
            "waiting_per_lap": waiting,
        }
    return doc


@command("zones")
def zones_command(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (.yaml, .yml, .toml, .json).")],
    output: Annotated[
        Path, typer.Option("--output", "-o", help="Where to write the zone table (JSON).")
    ],
    solution: Annotated[Path | None, typer.Option(
        "--solution", help="Also bound the waiting per lap of these controllers and the "
                           "stability margin that survives it.")] = None,
    policy: Annotated[str | None, typer.Option(
        "--policy", help="Supervisor policy for --solution: fcfs (default) or "
        "tightest-margin.")] = None,
) -> None:
    """Find the collision zones: stretches where two robots could come closer than their
    body radii plus the safety distance, merged so that every stop point (one braking
    distance before an entry) lies outside every zone.

    Exit status 2 for an invalid scenario or solution, or when a robot is within clearance of
    another path along its whole loop. Nothing is written on error.
    """
    check_suffix(output, (".json",))
    inputs = {"scenario file": scenario, "--solution": solution}
    check_inputs(inputs)
    check_outputs({"--output": output}, inputs)

    from rich.console import Console
    from rich.table import Table

    from persimon.avoidance import Supervisor
    from persimon.scenario import load_scenario

    if policy is not None and policy not in Supervisor.policies:
        msg = f"--policy must be one of {', '.join(Supervisor.policies)} (got {policy!r})"
        raise InputError(msg)
    if policy is not None and solution is None:
        msg = f"--policy {policy} needs --solution (the waiting bounds depend on the speeds)"
        raise InputError(msg)
    policy = policy or "fcfs"
    sc = load_scenario(scenario)
    sol = None
    if solution is not None:
        from persimon.controllers import load_solution

        sol = load_solution(solution, sc)
    doc = zones_document(sc, sol, policy)
    write_json(output, doc)

    table = Table(title=f"{len(doc['zones'])} collision zones → {output}")
    for col in ("zone", "robot", "stop (m)", "entry (m)", "exit (m)", "length (m)"):
        table.add_column(col, justify="left" if col in ("zone", "robot") else "right")
    for z in doc["zones"]:
        for k, m in enumerate(z["robots"]):
            table.add_row(str(z["id"]) if k == 0 else "", m["name"], f"{m['stop']:.3f}",
                          f"{m['entry']:.3f}", f"{m['exit']:.3f}",
                          f"{m['exit'] - m['entry']:.3f}")
    console = Console()
    console.print(table)
    if "guarantee" in doc:
        g = doc["guarantee"]
        waits = ", ".join(f"{n} {w:.3f} s" for n, w in g["waiting_per_lap"].items())
        console.print(
            f"{policy}: worst-case waiting per lap {waits}; margin {g['nominal_margin']:.6g} "
            f"→ guaranteed {g['margin']:.6g} field units/s"
        )
