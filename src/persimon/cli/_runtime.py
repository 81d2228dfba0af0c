"""Runtime commands: ``agent`` (one robot process), ``run``, ``replay``, ``clear-zone``."""

from __future__ import annotations

import logging
import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from persimon.cli._app import check_suffix, command
from persimon.cli._checks import (
    check_adaptive,
    check_endpoints,
    check_inputs,
    check_number,
    check_outputs,
    check_port,
    check_session,
)
from persimon.errors import InputError

#: The estimator options ``agent`` and ``run`` share (run passes them to every agent).
PriorOption = Annotated[str | None, typer.Option(
    "--prior", help="--adaptive: scale:K (K × the scenario's production) or a file with one "
                    "rate per point.")]
ReplanEveryOption = Annotated[float, typer.Option(
    "--replan-every", help="--adaptive: laps between re-plans.")]

__all__ = ["agent_command", "clear_zone_command", "replay_command", "run_command"]

_EP = "Zenoh endpoint, e.g. tcp/127.0.0.1:7447 (repeatable; default: the loopback mesh)."


def _check_rates(speedup: float, drop: float, duplicate: float, delay: float) -> None:
    check_number("--speedup", speedup, low=0.0, low_open=True, high=1e6)
    check_number("--drop", drop, low=0.0, high=1.0)
    check_number("--duplicate", duplicate, low=0.0, high=1.0)
    check_number("--delay", delay, low=0.0, unit="s")


@command("agent")
def agent_command(
    scenario: Annotated[Path, typer.Argument(help="Scenario file.")],
    solution: Annotated[Path, typer.Option("--solution", help="Solution file (persimon solve).")],
    robot: Annotated[str, typer.Option("--robot", help="Name of the robot this process runs.")],
    zones: Annotated[Path | None, typer.Option(
        "--zones", help="Zone table (JSON); default: computed from the scenario, inflated by "
                        "the tracking margin.")] = None,
    session: Annotated[str, typer.Option("--session", help="Session name of the run.")
                       ] = "persimon",
    speedup: Annotated[float, typer.Option("--speedup", help="Simulated s per wall s.")] = 1.0,
    duration: Annotated[float, typer.Option(
        "--duration", help="Simulated seconds to run (default: until killed).")] = math.inf,
    epoch: Annotated[float | None, typer.Option(
        "--epoch", help="Wall time (Unix s) of simulated time 0, shared by a run's agents; "
                        "default: now.")] = None,
    wait_start: Annotated[bool, typer.Option(
        "--wait-start", help="Wait for the runner's start message (it carries the epoch).")
    ] = False,
    exit_with_parent: Annotated[bool, typer.Option(
        "--exit-with-parent", help="Stop when the parent process (the runner) is gone.")
    ] = False,
    start: Annotated[float | None, typer.Option(
        "--start", help="Start arc length (m); default: the scenario's.")] = None,
    pose: Annotated[str | None, typer.Option(
        "--pose", help="Re-localise after a restart: X,Y[,S] (m; S the last unwrapped arc "
                       "length, keeps the lap count). The robot starts at rest at the "
                       "projection of (X, Y) onto its path.")] = None,
    listen: Annotated[list[str] | None, typer.Option("--listen", help=_EP)] = None,
    connect: Annotated[list[str] | None, typer.Option("--connect", help=_EP)] = None,
    base_port: Annotated[int, typer.Option(
        "--base-port", help="Loopback mesh: robot i listens on base + i, the monitor on "
                            "base + n.")] = 7447,
    zenoh_config: Annotated[Path | None, typer.Option(
        "--zenoh-config", help="Zenoh JSON5 configuration file (real networks).")] = None,
    tracking_margin: Annotated[float, typer.Option(
        "--tracking-margin", help="Tracking error bound added to the zones (m).")] = 0.05,
    lease: Annotated[float, typer.Option("--lease", help="Grant lease (wall s).")] = 1.0,
    retry: Annotated[float, typer.Option(
        "--retry", help="Request retransmission period (wall s).")] = 0.1,
    request_lead: Annotated[float, typer.Option(
        "--request-lead", help="Ask for a zone this long (wall s) before braking would have "
                               "to start (0: two steps before; the clock of a held robot "
                               "waits for the grant; give 0.3 with --ros2).")] = 0.0,
    lookback: Annotated[float, typer.Option(
        "--lookback", help="A robot held at a zone lets its simulated clock fall this far "
                           "(wall s) behind, so a grant is taken at the scenario time it was "
                           "given, not when it arrives (0: off).")] = 1.0,
    drop: Annotated[float, typer.Option("--drop", help="Fault injection: drop probability.")
                    ] = 0.0,
    duplicate: Annotated[float, typer.Option(
        "--duplicate", help="Fault injection: duplication probability.")] = 0.0,
    delay: Annotated[float, typer.Option(
        "--delay", help="Fault injection: uniform random delay up to this (wall s).")] = 0.0,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the fault injection.")] = 0,
    stop_at: Annotated[str | None, typer.Option(
        "--stop-at", help="Disturbance: at simulated time T brake to rest and stay D "
                          "simulated s (T,D), e.g. to see a synchronised plan's phase "
                          "drift.")] = None,
    verbose: Annotated[bool, typer.Option("--verbose", help="Log warnings to stderr.")] = False,
    ros2: Annotated[bool, typer.Option(
        "--ros2", help="Also drive a ROS 2 robot over rmw_zenoh: Twist on <ns>/cmd_vel, the "
                       "reference on <ns>/persimon/reference, Odometry from <ns>/odom "
                       "(docs/ros2.md; needs persimon[ros2]).")] = False,
    ros_domain: Annotated[int, typer.Option("--ros-domain", help="ROS domain id (--ros2).")
                          ] = 0,
    ros_namespace: Annotated[str | None, typer.Option(
        "--ros-namespace", help="ROS namespace (--ros2), default /<robot>.")] = None,
    adaptive: Annotated[bool, typer.Option(
        "--adaptive", help="Estimate the production from this robot's own observations and "
                           "re-plan its own controller (docs/fields.md); needs --prior.")
    ] = False,
    prior: PriorOption = None,
    replan_every: ReplanEveryOption = 2.0,
    observation_noise: Annotated[float, typer.Option(
        "--observation-noise", help="--adaptive: standard deviation of each observed field "
                                    "increment (field units); seeded by --seed.")] = 0.0,
) -> None:
    """Run one robot as its own process: its speed controller, its path and the zone table.

    Prints a one-line JSON summary (laps, zone entries, waiting, tracking error; with
    --adaptive its re-plans and estimates) at the end.
    """
    _check_rates(speedup, drop, duplicate, delay)
    check_number("--duration", duration, low=0.0, low_open=True, unit="s", allow_inf=True)
    check_number("--epoch", epoch, unit="s")
    check_number("--start", start, low=0.0, unit="m")
    check_number("--tracking-margin", tracking_margin, low=0.0, unit="m")
    check_number("--lease", lease, low=0.0, low_open=True, unit="s")
    check_number("--retry", retry, low=0.0, low_open=True, unit="s")
    check_number("--request-lead", request_lead, low=0.0, unit="s")
    check_number("--lookback", lookback, low=0.0, unit="s")
    forced: tuple[float, float] | None = None
    if stop_at is not None:
        try:
            t_stop, d_stop = (float(v) for v in stop_at.split(","))
        except ValueError:
            t_stop = d_stop = math.nan
        if not (math.isfinite(t_stop) and math.isfinite(d_stop) and t_stop >= 0
                and d_stop >= 0):
            msg = (f"--stop-at must be T,D: two numbers >= 0 (simulated s), e.g. 30,5 "
                   f"(got {stop_at!r})")
            raise InputError(msg)
        forced = (t_stop, d_stop)
    check_port("--base-port", base_port)
    check_session("--session", session)
    check_endpoints("--listen", listen)
    check_endpoints("--connect", connect)
    if not robot.strip():
        msg = "--robot must name a robot of the scenario (got an empty name)"
        raise InputError(msg)
    check_inputs({"scenario file": scenario, "--solution": solution, "--zones": zones,
                  "--zenoh-config": zenoh_config})

    from persimon.runtime import AgentConfig, Faults, make_agent
    from persimon.runtime._agent import summary_line

    logging.basicConfig(level=logging.INFO if verbose else logging.ERROR, stream=sys.stderr)
    config = AgentConfig(session=session, speedup=speedup, epoch=epoch,
                         wait_start=wait_start, exit_with_parent=exit_with_parent,
                         duration=duration,
                         lease=lease, retry=retry, request_lead=request_lead,
                         lookback=lookback, forced_stop=forced,
                         faults=Faults(drop=drop, duplicate=duplicate, delay=delay, seed=seed),
                         listen=tuple(listen or ()), connect=tuple(connect or ()),
                         zenoh_config=None if zenoh_config is None else str(zenoh_config))
    where: tuple[float, ...] | None = None
    if pose is not None:
        try:
            where = tuple(float(v) for v in pose.split(","))
        except ValueError:
            where = ()
        if len(where) not in (2, 3) or not all(math.isfinite(v) for v in where):
            msg = f"--pose must be X,Y or X,Y,S with finite numbers in metres (got {pose!r})"
            raise InputError(msg)
    a = make_agent(str(scenario), str(solution), robot, config,
                   zones_path=None if zones is None else str(zones), start=start,
                   tracking_margin=tracking_margin, base_port=base_port, pose=where)
    if adaptive or prior is not None:
        from persimon.runtime._estimator import attach_estimator

        attach_estimator(a, str(scenario), str(solution), adaptive=adaptive, prior=prior,
                         replan_every=replan_every, noise=observation_noise, seed=seed)
    if ros2:
        from persimon.ros2 import Ros2Bridge, Ros2Settings

        a.io = Ros2Bridge(Ros2Settings(domain=ros_domain, namespace=ros_namespace or f"/{robot}",
                                       node=f"persimon_{robot}"))
    out = a.run()
    if a.estimator is not None:
        out["adaptive"] = a.estimator.record()
    print(summary_line(out), flush=True)


@command("run")
def run_command(
    scenario: Annotated[Path, typer.Argument(help="Scenario file.")],
    solution: Annotated[Path, typer.Option("--solution", help="Solution file (persimon solve).")],
    duration: Annotated[float, typer.Option("--duration", help="Simulated seconds.")],
    log: Annotated[Path, typer.Option("--log", help="JSON-lines log to write.")],
    speedup: Annotated[float, typer.Option("--speedup", help="Simulated s per wall s.")] = 1.0,
    replay_out: Annotated[Path | None, typer.Option(
        "--replay-out", help="Also write the log replayed as a simulation file (JSON).")] = None,
    base_port: Annotated[int | None, typer.Option(
        "--base-port", help="First loopback port (default: a free range).")] = None,
    live: Annotated[bool, typer.Option("--live/--no-live", help="Show the live table.")] = True,
    drop: Annotated[float, typer.Option("--drop", help="Fault injection in every agent.")
                    ] = 0.0,
    delay: Annotated[float, typer.Option("--delay", help="Fault injection (wall s).")] = 0.0,
    duplicate: Annotated[float, typer.Option("--duplicate", help="Fault injection.")] = 0.0,
    ros2: Annotated[bool, typer.Option(
        "--ros2", help="Every agent also drives a ROS 2 robot in namespace /<robot> "
                       "(persimon agent --ros2, docs/ros2.md).")] = False,
    ros_domain: Annotated[int, typer.Option("--ros-domain", help="ROS domain id (--ros2).")
                          ] = 0,
    adaptive: Annotated[bool, typer.Option(
        "--adaptive", help="Every agent estimates the production from its own observations "
                           "and re-plans its own controller (persimon agent --adaptive, "
                           "docs/fields.md); needs --prior. The loss per lap is then reported "
                           "against the initial plan's bound, not checked.")] = False,
    prior: PriorOption = None,
    replan_every: ReplanEveryOption = 2.0,
    observation_noise: Annotated[float, typer.Option(
        "--observation-noise", help="--adaptive: standard deviation of each observed field "
                                    "increment (field units); every agent's sensor uses "
                                    "seed 0.")
    ] = 0.0,
) -> None:
    """Run one agent process per robot plus the monitor; log poses, field and separations.

    Exit status 6 if two robots came closer than their clearance.
    """
    check_number("--duration", duration, low=0.0, low_open=True, unit="s", kind="a time")
    _check_rates(speedup, drop, duplicate, delay)
    # The robot count is not known yet; the port range is checked again by the runner.
    check_port("--base-port", base_port, 2)
    check_suffix(log, (".jsonl",), "--log")
    inputs: dict[str, Path | None] = {"scenario file": scenario, "--solution": solution}
    agent_args: list[str] = ["--ros2", "--ros-domain", str(ros_domain)] if ros2 else []
    if adaptive or prior is not None:
        prior = check_adaptive(adaptive, prior, "only adaptive agents estimate and re-plan")
        check_number("--replan-every", replan_every, low=0.0, low_open=True, unit="laps")
        check_number("--observation-noise", observation_noise, low=0.0, unit="field units")
        if not prior.startswith("scale:"):
            inputs["--prior"] = Path(prior)
            prior = str(Path(prior).resolve())
        agent_args += ["--adaptive", "--prior", prior, "--replan-every", repr(replan_every),
                       "--observation-noise", repr(observation_noise)]
    check_inputs(inputs)
    if replay_out is not None:
        # Checked before the (long) run, not after it.
        check_suffix(replay_out, (".json", ".npz"), "--replay-out")
    check_outputs({"--log": log, "--replay-out": replay_out}, inputs)

    from persimon.errors import RuntimeFault
    from persimon.runtime import Faults, replay_log, run
    from persimon.sim import write_simulation

    faults = Faults(drop=drop, delay=delay, duplicate=duplicate)
    res = run(scenario, solution, duration, speedup=speedup, log=log, base_port=base_port,
              faults=faults, live=live and sys.stdout.isatty(), agent_args=agent_args)
    s = res.summary
    from rich.console import Console

    from persimon.runtime._report import report_table

    out = Console(highlight=False)
    if not out.is_terminal:
        out = Console(highlight=False, width=120)  # a log file gets the table unwrapped
    for pair, v in s["min_separation"].items():
        d = "-" if v["distance"] is None else f"{v['distance']:.3f}"
        print(f"min separation {pair}: {d} m (clearance {v['clearance']:.3f} m)")
    # Laps from each robot's start, the table's figure (one figure).
    laps = {k: r["laps"] for k, r in s.get("robots", {}).items()}
    print(f"peak field {s['peak_field']:.6g}; laps " +
          ", ".join(f"{k} {'-' if v is None else format(v, '.2f')}" for k, v in laps.items())
          + f"; log {log}")
    out.print(report_table(s, float(s["peak_field"])))
    for name, a in res.agents.items():
        ad = (a or {}).get("adaptive")
        if ad:
            applied = sum("applied_at" in r for r in ad["replans"])
            print(f"adaptive {name}: {len(ad['replans'])} re-plans ({applied} applied) from its "
                  f"{ad['own_points']} own points; estimates in the log's agent summary")
    for b in res.breaches:
        out.print(f"[red]breach: {b}[/red]")
    if replay_out is not None:
        write_simulation(replay_out, replay_log(log))
    if res.breaches and not res.collisions:
        msg = f"{len(res.breaches)} breach(es) of the plan's bounds: {res.breaches[0]}; see {log}"
        raise RuntimeFault(msg)
    if res.collisions:
        msg = (f"robots {', '.join(res.collisions)} came closer than their clearance; see the "
               f"separation records in {log}")
        raise RuntimeFault(msg)
    bad = {k: v for k, v in res.exit_codes.items() if v not in (0, None)}
    if bad:
        msg = f"agents exited with errors: {bad}; run one with persimon agent --verbose"
        raise RuntimeFault(msg)


@command("replay")
def replay_command(
    log: Annotated[Path, typer.Argument(help="JSON-lines log of persimon run.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="Simulation file to write.")],
    scenario: Annotated[Path | None, typer.Option(
        "--scenario", help="Scenario file (default: the one named in the log).")] = None,
) -> None:
    """Replay a runtime log as a simulation file (same keys as persimon simulate)."""
    check_suffix(output, (".json", ".npz"))
    inputs = {"LOG": log, "--scenario": scenario}
    check_inputs(inputs)
    check_outputs({"--output": output}, inputs)

    from persimon.runtime import replay_log
    from persimon.scenario import load_scenario
    from persimon.sim import write_simulation

    sc = None if scenario is None else load_scenario(scenario)
    result = replay_log(log, sc)
    write_simulation(output, result)
    print(f"peak field {result.peak_field:.6g} over {result.duration:g} s → {output}")


@command("clear-zone")
def clear_zone_command(
    zone: Annotated[int, typer.Option("--zone", help="Zone id (from the zone table).")],
    robot: Annotated[str, typer.Option("--robot", help="The dead robot that blocks it.")],
    connect: Annotated[list[str], typer.Option(
        "--connect", help="Zenoh endpoint of a running agent, e.g. tcp/127.0.0.1:7447 "
        "(repeatable; at least one).")],
    session: Annotated[str, typer.Option("--session", help="Session name of the run.")
                       ] = "persimon",
    repeat: Annotated[int, typer.Option("--repeat", help="Times to send the command.")] = 5,
) -> None:
    """Operator: declare that dead robot ROBOT is no longer in ZONE, so it stops blocking it.

    Only do this once the robot is known to be physically out of the zone. Exit status 6 when
    no agent of the session is seen at the endpoints (nothing was cleared).
    """
    if not robot.strip():
        msg = "clear-zone --robot must name the dead robot (got an empty name)"
        raise InputError(msg)
    check_session("--session", session)
    check_endpoints("--connect", connect)

    from persimon.runtime import clear_zone

    clear_zone(session, zone, robot, connect, repeat=repeat)
    print(f"sent clear of zone {zone} for {robot} to session {session}")
