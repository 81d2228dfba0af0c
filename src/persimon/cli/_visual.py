"""``persimon plot``, ``persimon animate`` and ``persimon report``: figures, animations, reports.

Each command reads the scenario (and the solution and simulation files it needs), checks that
they belong together, draws, and writes its output atomically: on any error nothing is
written and the exit status is 2.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from persimon._io import check_allocation
from persimon.cli._app import command
from persimon.cli._checks import check_inputs, check_number, check_outputs
from persimon.errors import InputError, SolutionFileError

__all__ = ["PLOT_KINDS", "animate_command", "plot_command", "report_command"]

#: The figures ``persimon plot --kind`` draws, and the files each one needs.
PLOT_KINDS = {
    "map": (),
    "speed": ("solution",),
    "surface": ("simulation",),
    "snapshot": ("simulation",),
    "max-field": ("simulation",),
    "slack": ("solution",),
}

_IMAGE_SUFFIXES = (".png", ".svg", ".pdf")
#: Animation frame size in inches (``render_frames``' default) and bytes per RGB pixel.
_FRAME_INCHES = (6.4, 5.6)
#: Largest raster side in pixels: the Agg renderer refuses 2^16 and more.
_MAX_PIXELS_SIDE = 32768


def _check_frames(option: str, frames: int, dpi: float) -> None:
    """Rendered frames are kept in memory as RGB images until written."""
    w, h = (_FRAME_INCHES[0] * dpi, _FRAME_INCHES[1] * dpi)
    check_allocation(f"{option} {frames}", float(frames + 1) * w * h * 3,
                     f"{frames + 1} frames of {w:.0f} x {h:.0f} RGB pixels")


def _check_inputs_outputs(
    outputs: dict[str, Any], scenario: Path, solution: Path | None, simulations: list[Path],
    extra: dict[str, Any] | None = None,
) -> None:
    inputs = {"scenario file": scenario, "--solution": solution, "--simulation": simulations,
              **(extra or {})}
    check_inputs(inputs)
    check_outputs(outputs, inputs)


def _load_inputs(
    scenario_path: Path, solution_path: Path | None, simulation_paths: list[Path]
) -> tuple[Any, Any, list[Any]]:
    from persimon.controllers import load_solution, with_solution_starts
    from persimon.scenario import load_scenario
    from persimon.sim import load_simulation

    scenario = load_scenario(scenario_path)
    solution = None if solution_path is None else load_solution(solution_path, scenario)
    scenario = with_solution_starts(scenario, solution)
    sims = []
    names = tuple(r.name for r in scenario.robots)
    for p in simulation_paths:
        sim = load_simulation(p)
        if tuple(sim.robot_names) != names or sim.n_points != len(scenario.points.xy):
            msg = (
                f"{p}: the simulation has robots {list(sim.robot_names)} and {sim.n_points} "
                f"points but the scenario has robots {list(names)} and "
                f"{len(scenario.points.xy)} points; pass the simulation of the same scenario"
            )
            raise SolutionFileError(msg)
        sims.append(sim)
    return scenario, solution, sims


def _check_output(output: Path, suffixes: tuple[str, ...], option: str = "--output") -> None:
    if output.suffix.lower() not in suffixes:
        msg = (
            f"{option} {output}: the file name must end in {' or '.join(suffixes)} "
            f"(got {output.suffix or 'no suffix'!r})"
        )
        raise InputError(msg)


def _save_figure(fig: Any, output: Path, dpi: float) -> None:
    from persimon._io import atomic_write

    w, h = (float(x) * dpi for x in fig.get_size_inches())
    if output.suffix.lower() == ".png" and max(w, h) > _MAX_PIXELS_SIDE:
        msg = (
            f"--dpi {dpi:g}: the image would be {w:.0f} x {h:.0f} pixels, more than "
            f"{_MAX_PIXELS_SIDE} on a side; give a smaller --dpi"
        )
        raise InputError(msg)
    check_allocation(f"--dpi {dpi:g}", w * h * 4, f"{w:.0f} x {h:.0f} RGBA pixels")

    def write(tmp: Path) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
        fig.savefig(tmp, format=output.suffix.lower().lstrip("."), dpi=dpi)

    atomic_write(output, write)


def _instant(scenario: Any, sim: Any, time: float | None) -> tuple[float, np.ndarray]:
    """The exact field at ``time`` (the end of the run by default).

    A snapshot kept in the file is used as is; any other time inside the run is recomputed
    exactly from the file's own trajectories (as ``persimon animate`` does), which needs a run
    that started from a zero field with deterministic production (checked on the final field).
    """
    t0 = float(sim.t_start)
    t_end = float(t0 + sim.duration)
    tol = 1e-9 * max(1.0, abs(t_end))
    if time is None or abs(time - t_end) <= tol:
        return t_end, np.asarray(sim.final_field, dtype=np.float64)
    if not (np.isfinite(time) and t0 - tol <= time <= t_end + tol):
        msg = f"--time {time:g} is outside the simulated run [{t0:g}, {t_end:g}] s"
        raise InputError(msg)
    st = sim.snapshot_times
    if st is not None and sim.snapshots is not None and len(st):
        st = np.asarray(st, dtype=np.float64)
        k = int(np.argmin(np.abs(st - time)))
        if abs(st[k] - time) <= 1e-6 * max(1.0, abs(time)):
            return float(st[k]), np.asarray(sim.snapshots[k], dtype=np.float64)
    from persimon.plotting import ensure_snapshots

    rerun = ensure_snapshots(scenario, sim, times=[float(time)])
    return float(time), np.asarray(rerun.snapshots[0], dtype=np.float64)


@command("plot")
def plot_command(
    scenario: Annotated[Path | None, typer.Argument(
        help="Scenario file (.yaml, .yml, .toml, .json); not with --sweep.")] = None,
    kind: Annotated[
        str, typer.Option("--kind", "-k", help="map, speed, surface, snapshot, max-field or slack.")
    ] = "map",
    output: Annotated[
        Path, typer.Option("--output", "-o", help="Image to write (.png, .svg or .pdf).")
    ] = Path("figure.png"),
    solution: Annotated[
        Path | None,
        typer.Option("--solution", help="Solution file (speed, slack; map: ring its binding "
                     "points)."),
    ] = None,
    simulation: Annotated[
        list[Path] | None,
        typer.Option(
            "--simulation",
            help="Simulation file (surface, snapshot, max-field); give it twice for max-field to "
            "compare two runs (e.g. optimal, then constant speed).",
        ),
    ] = None,
    robot: Annotated[
        str | None,
        typer.Option("--robot", help="speed: only this robot (name); all robots by default."),
    ] = None,
    time: Annotated[
        float | None,
        typer.Option(
            "--time",
            help="surface, snapshot: a time (s) inside the run, the end by default; the field "
            "there is exact (a kept snapshot, or recomputed from the trajectories).",
        ),
    ] = None,
    zones: Annotated[
        bool, typer.Option("--zones/--no-zones", help="map: draw the collision zones.")
    ] = False,
    dpi: Annotated[float, typer.Option("--dpi", help="Resolution of raster output.")] = 100.0,
    sweep: Annotated[Path | None, typer.Option(
        "--sweep", help="A results table of persimon sweep: draw --y against --x (same as "
        "persimon plot-sweep).")] = None,
    x: Annotated[str | None, typer.Option("--x", help="--sweep: column on the x axis.")] = None,
    y: Annotated[str | None, typer.Option("--y", help="--sweep: column on the y axis.")] = None,
    group: Annotated[str | None, typer.Option(
        "--group", help="--sweep: one line per value of this column.")] = None,
) -> None:
    """Draw one figure of a scenario, solution or simulation to an image file."""
    if sweep is not None:
        if scenario is not None or solution is not None or simulation:
            msg = "--sweep draws a results table alone; drop the scenario, --solution, --simulation"
            raise InputError(msg)
        if x is None or y is None:
            msg = "--sweep needs --x COLUMN and --y COLUMN"
            raise InputError(msg)
        from persimon.cli._sweep import plot_sweep_command

        plot_sweep_command(sweep, x, y, group=group, output=output)
        return
    if x is not None or y is not None or group is not None:
        msg = "--x, --y and --group apply to --sweep only"
        raise InputError(msg)
    if scenario is None:
        msg = "plot needs a SCENARIO file (or --sweep TABLE)"
        raise InputError(msg)
    if kind not in PLOT_KINDS:
        msg = f"--kind must be one of {', '.join(PLOT_KINDS)} (got {kind!r})"
        raise InputError(msg)
    check_number("--dpi", dpi, low=1.0, high=2400.0)
    check_number("--time", time, unit="s")
    _check_output(output, _IMAGE_SUFFIXES)
    sims_in = list(simulation or [])
    _check_inputs_outputs({"--output": output}, scenario, solution, sims_in)
    needs = PLOT_KINDS[kind]
    if "solution" in needs and solution is None:
        msg = f"--kind {kind} needs --solution FILE (a file written by persimon solve)"
        raise InputError(msg)
    if "simulation" in needs and not sims_in:
        msg = f"--kind {kind} needs --simulation FILE (a file written by persimon simulate)"
        raise InputError(msg)
    if len(sims_in) > (2 if kind == "max-field" else 1):
        msg = f"--kind {kind} takes at most {2 if kind == 'max-field' else 1} --simulation"
        raise InputError(msg)
    sc, sol, sims = _load_inputs(scenario, solution, sims_in)

    from matplotlib.figure import Figure

    from persimon import plotting

    if kind == "map":
        from persimon.avoidance import find_zones
        from persimon.planning import uncovered_points

        fig = plotting.plot_scenario(
            sc,
            zones=find_zones(sc) if zones else None,
            uncovered=uncovered_points(sc),
            binding=None if sol is None else sol.binding,
        ).ax.figure
    elif kind == "speed":
        names = [r.name for r in sc.robots]
        chosen = names if robot is None else [robot]
        if robot is not None and robot not in names:
            msg = f"--robot {robot!r} is not in the scenario (robots: {', '.join(names)})"
            raise InputError(msg)
        fig = Figure(figsize=(11.0, 4.0 * len(chosen)), layout="constrained")
        axes = fig.subplots(len(chosen), 2, width_ratios=[1.0, 1.4], squeeze=False)
        for row, name in enumerate(chosen):
            plotting.plot_speed_profile(sc, sol, name, (axes[row, 0], axes[row, 1]))
    elif kind in ("surface", "snapshot"):
        t, field = _instant(sc, sims[0], time)
        pos, waiting = plotting.robot_states(sc, sims[0], [t])
        if kind == "surface":
            fig = plotting.plot_field_surface(
                sc, field, pos[0],
                title=f"{plotting.field_word(sc).capitalize()} at t = {t:.1f} s"
            ).ax.figure
        else:
            fig = plotting.plot_field_snapshot(
                sc, field, pos[0], time=t, waiting=waiting[0]
            ).ax.figure
    elif kind == "max-field":
        labels = (sims_in[0].stem, sims_in[1].stem if len(sims_in) > 1 else "")
        fig = plotting.plot_max_field(
            sims[0], sims[1] if len(sims) > 1 else None, labels=labels
        ).ax.figure
    else:
        fig = plotting.plot_slack(sc, sol).ax.figure
    _save_figure(fig, output, dpi)
    typer.echo(f"wrote {output}")


@command("animate")
def animate_command(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (.yaml, .yml, .toml, .json).")],
    simulation: Annotated[
        Path, typer.Option("--simulation", help="Simulation file (persimon simulate).")
    ],
    output: Annotated[
        list[Path],
        typer.Option("--output", "-o", help="Animation to write, .gif or .mp4 (repeat for both)."),
    ],
    solution: Annotated[
        Path | None,
        typer.Option("--solution", help="Solution file; checked against the scenario (optional)."),
    ] = None,
    frames: Annotated[int, typer.Option("--frames", help="Number of frames.", min=1)] = 60,
    fps: Annotated[float, typer.Option("--fps", help="Frames per second (0.1 to 100).")] = 12.0,
    dpi: Annotated[
        float, typer.Option("--dpi", help="Pixels per inch (frames 6.4 x 5.6 in; 10 to 600).")
    ] = 80.0,
    progress: Annotated[
        bool, typer.Option("--progress/--no-progress", help="Progress bar on stderr.")
    ] = True,
) -> None:
    """Animate a simulation to GIF and/or MP4 (ffmpeg from the imageio-ffmpeg wheel).

    Frames show the exact field at evenly spaced times (points as circles whose area is
    proportional to the field) and the robots' footprints; robots waiting for a collision
    zone are drawn hollow and labelled "waiting". A simulation file without field snapshots
    is re-run exactly from its own trajectories.
    """
    check_number("--fps", fps, low=0.1, high=100.0)
    check_number("--dpi", dpi, low=10.0, high=600.0)
    for out in output:
        _check_output(out, (".gif", ".mp4"))
    _check_frames("--frames", frames, dpi)
    _check_inputs_outputs({"--output": output}, scenario, solution, [simulation])

    from persimon.plotting import animate

    sc, _, sims = _load_inputs(scenario, solution, [simulation])
    animate(sc, sims[0], output, n_frames=frames, fps=fps, dpi=dpi, progress=progress)
    for out in output:
        typer.echo(f"wrote {out}")


@command("report")
def report_command(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (.yaml, .yml, .toml, .json).")],
    solution: Annotated[Path, typer.Option("--solution", help="Solution file (persimon solve).")],
    output: Annotated[Path, typer.Option("--output", "-o", help="HTML file to write.")] = Path(
        "report.html"
    ),
    simulation: Annotated[
        list[Path] | None,
        typer.Option(
            "--simulation",
            help="Simulation file(s); the first is animated, the first two are compared.",
        ),
    ] = None,
    frames: Annotated[int, typer.Option("--frames", help="Animation frames.", min=1)] = 40,
    zones: Annotated[
        bool, typer.Option("--zones/--no-zones", help="Draw the collision zones on the map.")
    ] = False,
    title: Annotated[str, typer.Option("--title", help="Page title.")] = "persimon report",
    progress: Annotated[
        bool, typer.Option("--progress/--no-progress", help="Progress bar on stderr.")
    ] = True,
    synchronised: Annotated[
        Path | None,
        typer.Option("--synchronised", help="A synchronised solution file of the same "
                     "scenario (solve --schedule synchronised): a third column."),
    ] = None,
) -> None:
    """Write one self-contained HTML report (opens offline): scenario, solution table,
    figures and an animation player."""
    _check_output(output, (".html", ".htm"))
    sims_in = list(simulation or [])
    _check_frames("--frames", frames, 80.0)
    _check_inputs_outputs({"--output": output}, scenario, solution, sims_in,
                          {"--synchronised": synchronised})

    from persimon.plotting import figure_to_png, render_frames
    from persimon.report import standard_figures, write_report
    sc, sol, sims = _load_inputs(scenario, solution, sims_in)
    sync = None
    if synchronised is not None:
        from persimon.controllers import load_solution

        sync = load_solution(synchronised, sc)
        if sync.schedule != "synchronised":
            msg = (
                f"--synchronised {synchronised}: expected a synchronised solution file "
                f'("schedule": "synchronised"), got {sync.schedule!r}; pass the output of '
                "persimon solve --schedule synchronised"
            )
            raise InputError(msg)
    named = {}
    for p, s in zip(sims_in, sims, strict=True):
        key = p.stem
        while key in named:
            key += "'"
        named[key] = s
    zone_list = None
    if zones:
        from persimon.avoidance import find_zones

        zone_list = find_zones(sc)
    figs = standard_figures(sc, sol, named, zones=zone_list)
    pngs = {k: (caption, figure_to_png(f, dpi=90)) for k, (caption, f) in figs.items()}
    pngs_frames: list[bytes] = []
    times: Any = ()
    if sims:
        fr = render_frames(sc, sims[0], n_frames=frames, progress=progress)
        pngs_frames, times = fr.pngs(), fr.times
    write_report(
        output, sc, sol, named, figures=pngs, frames=pngs_frames, frame_times=times, title=title,
        synchronised=sync,
    )
    typer.echo(f"wrote {output}")
