"""persimon runtime commands: ``agent`` (one robot process), ``run``, ``replay``, ``clear-zone``."""

from __future__ import annotations

import logging
import math
import sys
from pathlib import Path

import typer

from persimon.cli._app import command

__all__: list[str] = []

_ENDPOINT_HELP = "Zenoh endpoint, e.g. tcp/127.0.0.1:7447 (repeatable; default: loopback mesh)."


@command("agent")
def agent(
    scenario: Path = typer.Argument(..., help="Scenario file."),
    solution: Path = typer.Option(..., "--solution", help="Solution file (persimon solve)."),
    robot: str = typer.Option(..., "--robot", help="Name of the robot this process runs."),
    zones: Path | None = typer.Option(None, "--zones", help="Zone table (JSON); default: "
                                      "computed from the scenario with the tracking margin."),
    session: str = typer.Option("persimon", "--session", help="Session name of the run."),
    speedup: float = typer.Option(1.0, "--speedup", help="Simulated seconds per wall second."),
    duration: float = typer.Option(math.inf, "--duration", help="Simulated seconds to run."),
    epoch: float | None = typer.Option(None, "--epoch", help="Wall time (Unix s) of "
                                       "simulated time 0, shared by the agents of a run."),
    start: float | None = typer.Option(None, "--start", help="Start arc length (m); "
                                       "default: the scenario's."),
    listen: list[str] = typer.Option([], "--listen", help=_ENDPOINT_HELP),
    connect: list[str] = typer.Option([], "--connect", help=_ENDPOINT_HELP),
    base_port: int = typer.Option(7447, "--base-port", help="Loopback mesh: robot i listens "
                                  "on base + i, the monitor on base + n."),
    zenoh_config: Path | None = typer.Option(None, "--zenoh-config",
                                             help="Zenoh JSON5 configuration (real networks)."),
    tracking_margin: float = typer.Option(0.05, "--tracking-margin",
                                          help="Tracking error bound added to zones (m)."),
    lease: float = typer.Option(1.0, "--lease", help="Grant lease (wall s)."),
    retry: float = typer.Option(0.1, "--retry", help="Request retransmission period (wall s)."),
    drop: float = typer.Option(0.0, "--drop", help="Fault injection: drop probability."),
    duplicate: float = typer.Option(0.0, "--duplicate", help="Fault injection: duplicate "
                                    "probability."),
    delay: float = typer.Option(0.0, "--delay", help="Fault injection: max delay (wall s)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the fault injection."),
    verbose: bool = typer.Option(False, "--verbose", help="Log protocol warnings to stderr."),
) -> None:
    """Run one robot as its own process: its speed controller, path and the zone table."""
    from persimon.runtime import AgentConfig, Faults, make_agent
    from persimon.runtime._agent import summary_line

    logging.basicConfig(level=logging.INFO if verbose else logging.ERROR, stream=sys.stderr)
    config = AgentConfig(session=session, speedup=speedup, epoch=epoch, duration=duration,
                         lease=lease, retry=retry,
                         faults=Faults(drop=drop, duplicate=duplicate, delay=delay, seed=seed),
                         listen=tuple(listen), connect=tuple(connect),
                         zenoh_config=None if zenoh_config is None else str(zenoh_config))
    a = make_agent(str(scenario), str(solution), robot, config,
                   zones_path=None if zones is None else str(zones), start=start,
                   tracking_margin=tracking_margin, base_port=base_port)
    print(summary_line(a.run()), flush=True)
