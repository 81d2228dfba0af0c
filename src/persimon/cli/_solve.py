"""``persimon solve SCENARIO -o FILE``: optimal speed controllers (theory §4)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from persimon._io import check_allocation, check_writable
from persimon.cli._app import check_suffix, command
from persimon.cli._checks import check_inputs, check_number, check_outputs, scenario_fields
from persimon.cli._gc import importing
from persimon.cli._progress import Stages
from persimon.cli._table import Out
from persimon.errors import InputError

__all__ = ["check_count", "solve_command"]


#: Memory per basis cell of one robot, measured: 705 MB at 100,000 cells (--count) on the
#: minimal example (coverage rows, LP matrices, verification arrays).
_BYTES_PER_CELL = 8 * 1024
#: Memory per row of <robot>_trajectory.csv: 11 float64 arrays plus about 120 B of text.
_BYTES_PER_TRAJECTORY_ROW = 208


def check_count(count: int, option: str = "--count") -> None:
    """Refuse a cell count below 1 or whose LP would pass the memory limit."""
    if count < 1:
        msg = f"{option} must be >= 1 (got {count})"
        raise InputError(msg)
    check_allocation(f"{option} {count}", count * _BYTES_PER_CELL,
                     f"{_BYTES_PER_CELL} B per cell and robot")


def _fmt(x: float | None, digits: int = 6) -> str:
    if x is None or not np.isfinite(x):
        return "-" if x is None else str(x)
    return f"{x:.{digits}g}"


@command("solve")
def solve_command(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (.yaml, .yml, .toml, .json).")],
    output: Annotated[Path, typer.Option("--output", "-o", help="Solution file to write (JSON).")],
    objective: Annotated[
        str | None,
        typer.Option(
            "--objective",
            help="margin (any number of robots), minmax (one robot; several robots with "
            "--schedule synchronised, its default there) or variance (the default for "
            "field.model: kalman; several robots on the synchronised schedule). Default: margin.",
        ),
    ] = None,
    schedule: Annotated[
        str | None,
        typer.Option("--schedule", help="independent (every robot its own period) or "
                     "synchronised (one common period, planned phases, conflict-free zones; "
                     "default for minmax with >= 2 robots)."),
    ] = None,
    min_margin: Annotated[
        float,
        typer.Option(
            "--min-margin", help="minmax: required stability margin δ >= 0 (field units/s)."
        ),
    ] = 0.0,
    basis: Annotated[
        str | None,
        typer.Option(
            "--basis", help="Override every robot's basis: rectangular, aligned or bspline."
        ),
    ] = None,
    count: Annotated[
        int | None, typer.Option("--count", help="Override the number of cells / basis functions.")
    ] = None,
    degree: Annotated[
        int | None, typer.Option("--degree", help="Override the B-spline degree.")
    ] = None,
    csv: Annotated[
        Path | None,
        typer.Option("--csv", help="Directory for <robot>_speed.csv (s_start, s_end, speed)."),
    ] = None,
    trajectory_rate: Annotated[
        float | None,
        typer.Option(
            "--trajectory-rate",
            help="Also write <robot>_trajectory.csv (t, x, y, heading, speed) for one lap at this "
            "rate in Hz (into --csv DIR, else beside the output).",
        ),
    ] = None,
    avoid_collisions: Annotated[
        bool,
        typer.Option(
            "--avoid-collisions",
            help="Plan for stop-and-go collision avoidance on crossing paths (margin only): the "
            "worst-case waiting per lap is added to each period, and the margin written is "
            "the guaranteed one.",
        ),
    ] = False,
    policy: Annotated[
        str | None,
        typer.Option("--policy", help="Supervisor policy with --avoid-collisions: fcfs "
                     "(default) or tightest-margin."),
    ] = None,
    then: Annotated[
        str,
        typer.Option(
            "--then",
            help="Second stage, keeping the objective within --optimality-gap: smooth (least "
            "total variation of the slowness along each path), fastest (most laps per hour) "
            "or none (the first LP's vertex as the solver returns it). minmax first "
            "maximises the margin at the optimal peak. With acceleration limits it is also "
            "the second stage of every step of the sequential LP on the drivable motion.",
        ),
    ] = "smooth",
    optimality_gap: Annotated[
        float,
        typer.Option(
            "--optimality-gap",
            help="Relative room in [0, 1) the second stage may take from the objective.",
        ),
    ] = 1e-6,
    progress: Annotated[
        bool | None,
        typer.Option("--progress/--no-progress", help="Show the stages (loading, coverage, "
                     "solving) and their times on stderr (default: when it is a terminal)."),
    ] = None,
) -> None:
    """Compute speed controllers that keep the field bounded, verify them, write JSON.

    margin: maximise the stability margin (the largest uniform error in the
    production rates the robots tolerate), any number of robots; each robot
    runs its own controller with its own period, no communication needed.
    minmax: minimise the steady-state peak field (several robots: synchronised
    schedule, one common period with planned phases and conflict-free zones,
    the peak certified by exact simulation; the start positions are written
    to the solution and simulate/animate/report run from them).
    variance: for a scenario with field.model: kalman, minimise the certified
    steady-state peak of the variance (theory §9); several robots get one
    common period, planned phases and conflict-free zones (theory §12).
    Then, by default, the objective is kept within --optimality-gap and the
    total variation of the slowness is minimised (--then smooth), so the
    speeds do not jump where nothing binds and the answer is unique.

    Exit status 2 for invalid input, 3 if no controller within the speed
    limits keeps every point bounded (the message names the points and the
    limit that binds), 4 if the solver fails or its answer does not survive
    recomputation within what the solver's tolerances allow. Nothing is
    written on error.
    """
    # Arguments and files first, before the (slow) import of the LP solver.
    check_number("--trajectory-rate", trajectory_rate, low=0.0, low_open=True, unit="Hz")
    check_number("--min-margin", min_margin, low=0.0)
    if count is not None:
        check_count(count)
    if policy is not None and not avoid_collisions:
        msg = f"--policy {policy} needs --avoid-collisions (it chooses the supervisor planned for)"
        raise InputError(msg)
    check_suffix(output, (".json",))
    check_inputs({"scenario file": scenario})
    if csv is not None and csv.exists() and not csv.is_dir():
        msg = f"--csv {csv}: is a file, expected a folder"
        raise InputError(msg)
    check_outputs({"--output": output}, {"scenario file": scenario})

    with importing():
        import persimon.geometry  # noqa: F401  (what load_scenario builds paths with)
        from persimon.scenario import check_coverable, load_scenario

    # Loading, coverage and the LP take a minute at millions of points: say where it goes.
    stage = Stages(progress)
    stage("loading the scenario")
    sc = load_scenario(scenario)
    kalman = sc.field_model.is_kalman
    objective = objective or ("variance" if kalman else "margin")
    if kalman != (objective == "variance"):
        msg = (
            f"--objective {objective} does not apply to this scenario's field "
            f"(field.model: {sc.field_model.model}); use "
            + ("--objective variance" if kalman else "margin or minmax (variance needs "
               "field.model: kalman)")
        )
        raise InputError(msg)
    if not kalman:
        stage("coverage")
        sc.coverage()  # cached on the scenario: computed here so that its stage gets its time
        with scenario_fields(scenario):
            check_coverable(sc)
    for i, robot in enumerate(sc.robots):
        if count is None and robot.basis.count is not None:
            check_count(robot.basis.count, f"robots[{i}].basis.count")
    if csv is not None or trajectory_rate is not None:
        where = csv if csv is not None else output.parent
        names = [f"{rb.name}_speed.csv" for rb in sc.robots] if csv is not None else []
        if trajectory_rate is not None:
            names += [f"{rb.name}_trajectory.csv" for rb in sc.robots]
        # A --csv folder that does not exist yet is created, and then holds no input.
        if where.is_dir():
            check_outputs({"--output": output, "--csv": [where / n for n in names]},
                          {"scenario file": scenario})

    with importing():
        from persimon.controllers import (
            Status,
            solve,
            write_solution,
            write_speed_csv,
            write_trajectory_csv,
        )
        from persimon.errors import InfeasibleError, SolverError

    if avoid_collisions and schedule == "synchronised":
        msg = (
            "--avoid-collisions plans stop-and-go for --schedule independent; a synchronised "
            "plan is conflict-free by construction (drop --avoid-collisions)"
        )
        raise InputError(msg)
    stage("solving")
    if kalman:
        if avoid_collisions or min_margin != 0.0 or schedule is not None:
            msg = (
                "--avoid-collisions, --min-margin and --schedule apply to the linear field, "
                "not variance"
            )
            raise InputError(msg)
        from persimon.controllers import solve_kalman

        with scenario_fields(scenario):
            sol = solve_kalman(sc, basis=basis, count=count, degree=degree)
    elif avoid_collisions:
        if objective != "margin" or basis is not None or degree is not None:
            msg = (
                "--avoid-collisions plans the margin objective on each robot's own basis "
                f"(got --objective {objective}"
                + (f", --basis {basis}" if basis is not None else "")
                + (f", --degree {degree}" if degree is not None else "")
                + "); drop those options"
            )
            raise InputError(msg)
        from persimon.avoidance import plan_with_avoidance

        if then != "smooth" or optimality_gap != 1e-6:
            # plan_with_avoidance (persimon.avoidance) plans with solve's default stages.
            msg = (
                "--then and --optimality-gap are not yet available with --avoid-collisions "
                f"(got --then {then}, --optimality-gap {optimality_gap:g}); drop them (the plan "
                "uses --then smooth --optimality-gap 1e-6)"
            )
            raise InputError(msg)
        with scenario_fields(scenario):
            sol, _ = plan_with_avoidance(sc, policy=policy or "fcfs", count=count)
    else:
        with scenario_fields(scenario):
            sol = solve(
                sc,
                objective,
                min_margin=min_margin,
                basis=basis,
                count=count,
                degree=degree,
                then=then,
                optimality_gap=optimality_gap,
                schedule=schedule,
            )
    stage.done()
    if sol.status is Status.INFEASIBLE:
        raise InfeasibleError(sol.message, sol.infeasible_points)
    if sol.status is not Status.OPTIMAL:
        msg = f"solve failed with status {sol.status.value}: {sol.message}"
        raise SolverError(msg)

    if trajectory_rate is not None:
        # Checked before the solution is written: one lap at this rate is the row count.
        rows = sum(float(r.period) * trajectory_rate for r in sol.robots)
        check_allocation(
            f"--trajectory-rate {trajectory_rate:g}", rows * _BYTES_PER_TRAJECTORY_ROW,
            f"{rows:.3g} rows of one lap at {trajectory_rate:g} Hz, "
            f"{_BYTES_PER_TRAJECTORY_ROW} B per row",
        )
    # Every output folder is made and checked first: a bad --csv must not leave the solution.
    if csv is not None:
        check_writable(csv, "--csv folder")
    write_solution(sol, output)
    if csv is not None:
        write_speed_csv(sol, csv)
    if trajectory_rate is not None:
        where = csv if csv is not None else output.parent
        write_trajectory_csv(
            sol, [r.path for r in sc.robots], [r.start for r in sc.robots], trajectory_rate, where
        )

    cs = sol.constant_speed
    cells = [
        [
            r.name,
            _fmt(r.period),
            _fmt(float(r.profile.speed.min())),
            _fmt(float(r.profile.speed.max())),
            _fmt(float(cs.periods[k])) if cs is not None else "-",
        ]
        for k, r in enumerate(sol.robots)
    ]
    out = Out()
    out.table(
        f"persimon solve ({sol.objective}) → {output}",
        [("robot", "left"), ("period (s)", "right"), ("min speed (m/s)", "right"),
         ("max speed (m/s)", "right"), ("period at v_max (s)", "right")],
        cells,
    )
    waiting = sol.stats.get("waiting_per_lap")
    if waiting:
        out.line(
            "worst-case waiting per lap: "
            + ", ".join(f"{n} {w:.3g} s" for n, w in waiting.items())
            + f"; nominal margin without waiting {_fmt(sol.stats.get('nominal_margin'))}"
        )
    if kalman:
        st = sol.stats
        out.line(
            f"certified steady-state variance peak: {_fmt(sol.predicted_max_field)} "
            f"(constant max speed: {_fmt(cs.predicted_max_field if cs else None)}; "
            + "; ".join(f"the linear field's {k.removeprefix('linear_').replace('_', ' ')}: "
                        f"{_fmt(v)}" for k, v in st["start_peaks"].items()
                        if k.startswith("linear_"))
            + f"); {st['accepted_steps']} accepted SLP steps"
        )
        return
    out.line(
        f"{'guaranteed ' if waiting else ''}stability margin: {_fmt(sol.stability_margin)} "
        f"field units/s (constant max speed: {_fmt(cs.stability_margin if cs else None)})"
    )
    if waiting and not sol.stability_margin > 0:
        # Written all the same (the worst case assumes every other robot arrives just ahead
        # at every zone on every lap), but the reader must not take it for a guarantee.
        other = "" if policy == "tightest-margin" else ", or try --policy tightest-margin"
        out.line(
            "no guarantee: with the worst-case waiting these controllers may let the field "
            "grow at the binding points, and no controller the planner tried does better; "
            f"give the paths fewer crossings or lower the minimum speeds{other}"
        )
    if sol.predicted_max_field is not None:
        out.line(
            f"predicted max field: {_fmt(sol.predicted_max_field)} "
            f"(constant max speed: {_fmt(cs.predicted_max_field if cs else None)})"
        )
    accel = sol.stats.get("acceleration")
    if accel:
        # The plan is drivable: report the largest acceleration and braking it really uses.
        out.line(
            f"drivable: largest acceleration used {_fmt(accel['peak_accel'])} m/s², braking "
            f"{_fmt(accel['peak_decel'])} m/s² ({accel['iterations']} sequential-LP iterations; "
            f"margin {_fmt(accel['start_value'])} with ramps added to the LP optimum)"
            if sol.objective == "margin"
            else f"drivable: largest acceleration used {_fmt(accel['peak_accel'])} m/s², braking "
            f"{_fmt(accel['peak_decel'])} m/s² ({accel['iterations']} sequential-LP iterations)"
        )
        if accel.get("above_cell_optimum"):
            out.line(
                f"note: the ramps add margin: drivable {_fmt(accel['value'])} > cell optimum "
                f"{_fmt(accel['cell_optimum'])} of this basis (a ramp is a speed no cell has); "
                "a finer basis raises the cell optimum too (docs/controllers.md)"
            )
    for st in sol.stats.get("stages", []):
        if st.get("status") == "skipped":
            out.line(f"note: --then {st['stage']} not run: {st['message']}")
    if sol.schedule == "synchronised":
        out.line(
            f"synchronised: common period {_fmt(sol.period)} s; start / laps per period: "
            + ", ".join(f"{r.name} {_fmt(r.start)} m / {r.laps_per_period}" for r in sol.robots)
            + f"; {sol.stats.get('iterations', 0)} LP iterations, certified peaks "
            + ", ".join(_fmt(p, 4) for p in sol.stats.get("peaks", []))
        )
    out.line(f"binding points: {len(sol.binding)}; status {sol.status.value} (verified)")
