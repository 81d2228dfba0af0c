"""The demo pipeline: embedded scenario → solve → simulate (optimal, constant) → figures, report."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from persimon._io import atomic_write
from persimon.errors import InputError, PersimonError, SolverError

__all__ = [
    "DEMO_SCENARIO",
    "DemoResult",
    "constant_max_speed_profiles",
    "demo_scenario",
    "demo_scenario_text",
    "run_demo",
]

#: File name of the embedded scenario inside the ``persimon.demo`` package.
DEMO_SCENARIO = "scenario.yaml"


def demo_scenario_text() -> str:
    """The embedded demo scenario file (YAML text)."""
    return resources.files("persimon.demo").joinpath(DEMO_SCENARIO).read_text(encoding="utf-8")


def demo_scenario() -> Any:
    """The embedded demo scenario as a frozen :class:`~persimon.scenario.Scenario`.

    Examples
    --------
    >>> sc = demo_scenario()
    >>> [r.name for r in sc.robots], [r.footprint_radius for r in sc.robots]
    (['perimeter', 'circle', 'ellipse'], [1.4, 1.3, 1.1])
    """
    import yaml

    from persimon.scenario import scenario_from_dict

    return scenario_from_dict(yaml.safe_load(demo_scenario_text()))


@dataclass(frozen=True)
class DemoResult:
    """What :func:`run_demo` computed and wrote.

    Attributes
    ----------
    out_dir : Path
    scenario : Scenario
    solution : Solution
        Maximum stability margin controllers.
    sim_optimal, sim_constant : SimulationResult
        The field from zero under the optimal speeds and at constant maximum speed, both
        with the collision supervisor's stops in the trajectories.
    stops_optimal, stops_constant : dict of str to tuple of Stop
        The supervisor's waits per robot in each run (empty without collision zones).
    files : dict of str to Path
        Every file written, by role.
    seconds : dict of str to float
        Wall-clock time of each stage.
    synchronised : Solution or None
        With ``run_demo(synchronised=True)``: the synchronised minmax plan (theory §12).
    sim_synchronised : SimulationResult or None
        Its supervised exact run from its own start positions.
    stops_synchronised : dict of str to tuple of Stop
        The supervisor's waits in that run (none for a conflict-free plan).
    synchronised_note : str
        Why there is no synchronised column, if it was asked for and none was certified.
    """

    out_dir: Path
    scenario: Any
    solution: Any
    sim_optimal: Any
    sim_constant: Any
    stops_optimal: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    stops_constant: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    synchronised: Any = None
    sim_synchronised: Any = None
    stops_synchronised: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    synchronised_note: str = ""

    @property
    def margin_optimal(self) -> float:
        """Stability margin of the optimal controllers (field units/s)."""
        return float(self.solution.stability_margin)

    @property
    def margin_constant(self) -> float:
        """Stability margin at constant maximum speed (field units/s)."""
        return float(self.solution.constant_speed.stability_margin)

    def summary_rows(self) -> list[tuple[str, ...]]:
        """(quantity, optimal, constant max speed[, synchronised]) rows of the summary table."""
        sol = self.solution
        cs = sol.constant_speed
        rows: list[tuple[str, ...]] = [
            (
                "stability margin (field units/s)",
                f"{self.margin_optimal:.4g}",
                f"{self.margin_constant:.4g}",
            ),
            (
                "peak field over the run",
                f"{self.sim_optimal.peak_field:.4g}",
                f"{self.sim_constant.peak_field:.4g}",
            ),
            (
                "final max field",
                f"{float(np.max(self.sim_optimal.final_field)):.4g}",
                f"{float(np.max(self.sim_constant.final_field)):.4g}",
            ),
        ]
        for r, rob in enumerate(sol.robots):
            rows.append(
                (
                    f"period of {rob.name} (s)",
                    f"{rob.period:.4g}",
                    f"{float(np.asarray(cs.periods)[r]):.4g}",
                )
            )

        def waits(stops: dict[str, tuple[Any, ...]]) -> str:
            every = [w for ws in stops.values() for w in ws]
            return f"{len(every)} ({sum(float(w.duration_s) for w in every):.1f} s)"

        rows.append(
            (
                "waits at collision zones (total)",
                waits(self.stops_optimal),
                waits(self.stops_constant),
            )
        )
        sync, ssim = self.synchronised, self.sim_synchronised
        if sync is None or ssim is None:
            return rows
        third = [
            f"{float(sync.stability_margin):.4g}",
            f"{ssim.peak_field:.4g}",
            f"{float(np.max(ssim.final_field)):.4g}",
            *(f"{r.period:.4g} ({r.laps_per_period} per {sync.period:.4g} s)"
              for r in sync.robots),
            waits(self.stops_synchronised),
        ]
        return [(*row, x) for row, x in zip(rows, third, strict=True)]

    def summary_table(self) -> Any:
        """A :class:`rich.table.Table` of the results and the files written."""
        from rich.table import Table

        t = Table(
            title=f"persimon demo: {len(self.scenario.points.xy)} points, "
            f"{len(self.scenario.robots)} robots, "
            f"{self.sim_optimal.duration:.0f} s simulated"
        )
        t.add_column("quantity")
        t.add_column("optimal speeds", justify="right")
        t.add_column("constant max speed", justify="right")
        pad: tuple[str, ...] = ("",)
        if self.synchronised is not None:
            t.add_column("synchronised", justify="right")
            pad = ("", "")
        for row in self.summary_rows():
            t.add_row(*row)
        if self.synchronised_note:
            t.caption = self.synchronised_note
        t.add_section()
        for role, path in self.files.items():
            t.add_row(f"wrote {role}", str(path), *pad)
        t.add_row("total time (s)", f"{sum(self.seconds.values()):.1f}", *pad)
        return t


def _write_bytes(path: Path, data: bytes) -> Path:
    def write(tmp: Path) -> None:
        tmp.write_bytes(data)

    return atomic_write(path, write)


def _robot_extra(
    scenario: Any, sim: Any, stops: dict[str, tuple[Any, ...]]
) -> dict[str, dict[str, Any]]:
    """``stops`` and ``min_distance`` per robot, as ``persimon simulate`` writes them."""
    import dataclasses

    from persimon.report import run_facts

    dist = run_facts(scenario, sim).min_distance
    out: dict[str, dict[str, Any]] = {}
    for name in sim.robot_names:
        near = {b if a == name else a: d for (a, b), d in dist.items() if name in (a, b)}
        out[name] = {
            "stops": [dataclasses.asdict(w) for w in stops.get(name, ())],
            "min_distance": near,
        }
    return out


def constant_max_speed_profiles(scenario: Any) -> list[Any]:
    """Each robot at ``v = v_max(s)`` everywhere (its fastest allowed speed profile)."""
    from persimon.avoidance import fastest_profiles

    return list(fastest_profiles(scenario).values())


def _synchronised_column(
    scenario: Any, zones: Any, duration: float, time_limit: float, min_margin: float,
    out: Path, files: dict[str, Path],
) -> tuple[Any, Any, dict[str, tuple[Any, ...]], str]:
    """The synchronised minmax plan, run under the supervisor from its own starts."""
    from persimon.avoidance import supervise
    from persimon.controllers import Status, solve, with_solution_starts, write_solution
    from persimon.sim import simulate, write_simulation

    sync = solve(scenario, "minmax", schedule="synchronised", time_limit=time_limit,
                 min_margin=min_margin)
    if sync.status is not Status.OPTIMAL:
        # No certified synchronised plan (e.g. acceleration limits where constant speeds
        # cannot stabilise): the column says why instead of showing numbers of no motion.
        return None, None, {}, f"synchronised: not available ({sync.message})"
    files["solution (synchronised)"] = Path(
        write_solution(sync, out / "solution_synchronised.json")
    )
    moved = with_solution_starts(scenario, sync)
    # The motion the robots drive (with acceleration limits: one constant speed each, which
    # is its own drivable motion).
    driven = {r.name: r.motion if r.limited else r.profile for r in sync.robots}
    motion: Any = sync
    stops: dict[str, tuple[Any, ...]] = {}
    if zones:
        run = supervise(moved, driven, duration, zones=zones)
        motion, stops = run.trajectories, dict(run.stops)
    sim = simulate(moved, motion, duration, samples=600)
    files["simulation (synchronised)"] = write_simulation(
        out / "simulation_synchronised.json", sim,
        robot_extra=_robot_extra(moved, sim, stops),
    )
    return sync, sim, stops, ""


def run_demo(
    out_dir: str | os.PathLike[str] = "persimon-demo",
    *,
    quick: bool = False,
    progress: bool = True,
    laps: float = 8.0,
    synchronised: bool = True,
    synchronised_time_limit: float = 60.0,
    synchronised_margin_share: float = 0.25,
) -> DemoResult:
    """Run the whole demo and write every output into ``out_dir``.

    The embedded scenario (three robots with footprints of 1.4, 1.3 and 1.1 m on a rounded
    rectangle, a circle and an ellipse over about 2 000 points with four production hot spots)
    is solved for the maximum stability margin, run under the stop-and-go collision
    supervisor (the circle and the ellipse share a collision zone) and simulated exactly from
    a zero field for ``laps`` periods of the slowest robot, under the optimal speeds and at
    constant maximum speed, then drawn. The animation shows one period of the slowest robot:
    the last one in which a robot waits, else the last one.

    Parameters
    ----------
    out_dir : path-like
        Output directory (created).
    quick : bool
        Fewer animation frames and a lower resolution (for tests).
    progress : bool
        Progress bar while rendering the animation.
    laps : float
        Simulated time in periods of the slowest optimal robot.
    synchronised : bool
        Also plan the synchronised minmax schedule (one common period, planned phases,
        conflict-free zones; theory §12), run it under the supervisor from its own start
        positions for the same time, and add it as a third column of the summary and the
        report. Without a certified plan the column says why (``synchronised_note``).
    synchronised_time_limit : float
        Search time limit of that plan (s).
    synchronised_margin_share : float
        The synchronised plan keeps at least this share of the optimal stability margin
        (``--min-margin``): the lowest peak that still tolerates a production error.

    Returns
    -------
    DemoResult

    Raises
    ------
    InputError
        If ``out_dir`` exists and is not a directory.
    SolverError
        If the margin LP does not return a verified optimum.
    """
    from persimon.avoidance import find_zones, supervise
    from persimon.controllers import Status, solve, write_solution
    from persimon.plotting import animate, figure_to_png
    from persimon.report import standard_figures, write_report
    from persimon.sim import simulate, write_simulation

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        msg = f"--out {out}: exists and is not a directory; give a directory to write into"
        raise InputError(msg)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    seconds: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        seconds[stage] = now - clock
        clock = now

    text = demo_scenario_text()
    scenario = demo_scenario()

    def write_text(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    files["scenario"] = atomic_write(out / "scenario.yaml", write_text)
    lap("scenario")

    solution = solve(scenario, "margin")
    if solution.status is not Status.OPTIMAL:
        msg = (
            f"the demo's margin LP ended with status {solution.status.value} "
            f"({solution.message}); expected a verified optimum"
        )
        raise SolverError(msg)
    files["solution"] = Path(write_solution(solution, out / "solution.json"))
    lap("solve")

    try:
        zones = find_zones(scenario)
    except PersimonError:
        # Paths too close all along for stop-and-go zones: run without the supervisor.
        zones = ()
    n_frames = 24 if quick else 60
    T = max(r.period for r in solution.robots)
    duration = float(laps) * T
    profiles = {r.name: r.profile for r in solution.robots}
    const = dict(zip(profiles, constant_max_speed_profiles(scenario), strict=True))
    motion_opt: Any = solution
    motion_const: Any = list(const.values())
    stops_opt: dict[str, tuple[Any, ...]] = {}
    stops_const: dict[str, tuple[Any, ...]] = {}
    if zones:
        # The circle and the ellipse pass within two body radii of each other: let the
        # stop-and-go supervisor keep them apart, and simulate the trajectories it produced.
        # The optimal plan is driven with its acceleration ramps where the robots have limits.
        driven = {r.name: r.motion if r.limited else r.profile for r in solution.robots}
        run_opt = supervise(scenario, driven, duration, zones=zones)
        run_const = supervise(scenario, const, duration, zones=zones)
        motion_opt, motion_const = run_opt.trajectories, run_const.trajectories
        stops_opt, stops_const = dict(run_opt.stops), dict(run_const.stops)
    # Animate one period of the slowest robot: the last one that holds a wait (so the
    # animation shows the supervisor at work), else the last one.
    mids = [float(w.at_t) + 0.5 * float(w.duration_s) for ws in stops_opt.values() for w in ws]
    end = duration if not mids else min(duration, max(max(mids) + 0.5 * T, T))
    window = np.linspace(end - T, end, n_frames + 1)
    waits = [
        (float(w.at_t), float(w.at_t) + float(w.duration_s))
        for ws in stops_opt.values()
        for w in ws
    ]
    # A frame already inside a wait shows it; only otherwise add one at the wait's middle
    # (never a near-duplicate of an existing frame, which GIF writers would merge).
    extra = [
        0.5 * (a + b)
        for a, b in waits
        if window[0] < 0.5 * (a + b) < window[-1] and not np.any((window >= a) & (window <= b))
    ]
    snap_times = np.union1d(window, extra)
    sim_opt = simulate(scenario, motion_opt, duration, samples=600, snapshot_times=snap_times)
    sim_const = simulate(scenario, motion_const, duration, samples=600)
    files["simulation (optimal)"] = write_simulation(
        out / "simulation_optimal.json",
        sim_opt,
        robot_extra=_robot_extra(scenario, sim_opt, stops_opt),
    )
    files["simulation (constant)"] = write_simulation(
        out / "simulation_constant.json",
        sim_const,
        robot_extra=_robot_extra(scenario, sim_const, stops_const),
    )
    lap("simulate")

    sync = sim_sync = None
    stops_sync: dict[str, tuple[Any, ...]] = {}
    note = ""
    if synchronised:
        keep = max(float(synchronised_margin_share) * float(solution.stability_margin), 0.0)
        sync, sim_sync, stops_sync, note = _synchronised_column(
            scenario, zones, duration, synchronised_time_limit, keep, out, files)
        lap("synchronised")

    dpi = 70 if quick else 90
    sims = {"optimal speeds": sim_opt, "constant max speed": sim_const}
    if sim_sync is not None:
        # Third in the simulation table (its waits and peak); the figures show the first two.
        sims["synchronised"] = sim_sync
    figures = standard_figures(scenario, solution, sims, zones=zones)
    # Render each figure once: the same PNG goes to its file and into the report.
    pngs = {key: (caption, figure_to_png(f, dpi=dpi)) for key, (caption, f) in figures.items()}
    for key, (_, png) in pngs.items():
        files[f"figure {key}"] = _write_bytes(out / f"{key}.png", png)
    lap("figures")

    frames = animate(
        scenario,
        sim_opt,
        [out / "animation.gif", out / "animation.mp4"],
        n_frames=None,
        fps=12.0,
        dpi=60 if quick else 80,
        progress=progress,
        title="optimal speeds: circle area proportional to the field",
    )
    files["animation (GIF)"] = out / "animation.gif"
    files["animation (MP4)"] = out / "animation.mp4"
    lap("animation")

    files["report"] = write_report(
        out / "report.html",
        scenario,
        solution,
        sims,
        figures=pngs,
        frames=frames.pngs(),
        frame_times=frames.times,
        fps=frames.fps,
        title="persimon demo report",
        synchronised=sync,
    )
    lap("report")
    return DemoResult(
        out, scenario, solution, sim_opt, sim_const, stops_opt, stops_const, files, seconds,
        sync, sim_sync, stops_sync, note,
    )
