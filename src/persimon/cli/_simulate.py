"""``persimon simulate SCENARIO --solution FILE --duration D -o FILE``: the exact field."""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from persimon._io import check_allocation, read_input_bytes, read_input_text
from persimon.cli._app import check_suffix, command
from persimon.cli._checks import check_inputs, check_number, check_outputs
from persimon.errors import InputError

__all__ = ["parse_per_point", "parse_true_production", "simulate_command"]

#: Show a progress bar when the run spans more laps than this.
_PROGRESS_LAPS = 200
#: Memory per sample time: times and max_field (16 B), and as JSON about 110 B more.
_BYTES_PER_SAMPLE = 128
#: Memory per kept field value: 8 B in the result; JSON output holds it again as text.
_BYTES_PER_SNAPSHOT_VALUE = {".npz": 8, ".json": 64}
#: Memory per trajectory knot (t, s: 16 B), and as JSON about 80 B more.
_BYTES_PER_KNOT = 96
#: Most random deposits a run may expect: about 10^5 per second are drawn and applied here
#: (1.4e6 in 11 s on the test machine), so 10^8 is already a quarter of an hour.
_MAX_DEPOSITS = 1e8


def _per_point_file(text: str) -> Path | None:
    """The file named by a per-point option, or None when it is a number (or scale:/shift:)."""
    try:
        float(text)
    except ValueError:
        kind, sep, _ = text.partition(":")
        if sep and kind in ("scale", "shift"):
            return None
        return Path(text)
    return None


def _read_values(path: Path, n: int, what: str) -> np.ndarray:
    """One number per point from a .npy, .json (list or {"values": [...]}) or CSV/text file."""
    try:
        if path.suffix.lower() == ".npy":
            import io

            v = np.load(io.BytesIO(read_input_bytes(path, f"--{what}")), allow_pickle=False)
        elif path.suffix.lower() == ".json":
            doc = json.loads(read_input_text(path, f"--{what}"))
            if isinstance(doc, dict):
                doc = doc.get("values", doc.get(what))
            v = np.asarray(doc, dtype=np.float64)
        else:
            rows = []
            for line in read_input_text(path, f"--{what}").splitlines():
                cells = [c.strip() for c in line.replace(";", ",").split(",") if c.strip()]
                if not cells:
                    continue
                try:
                    rows.append(float(cells[-1]))
                except ValueError:
                    if rows:  # only a header line may be non-numeric
                        raise
            v = np.asarray(rows, dtype=np.float64)
    except FileNotFoundError as e:
        msg = f"--{what}: file {path} does not exist"
        raise InputError(msg) from e
    except (OSError, ValueError, TypeError) as e:
        msg = f"--{what}: cannot read one number per point from {path} ({e})"
        raise InputError(msg) from e
    v = np.asarray(v, dtype=np.float64).ravel()
    if v.size != n:
        msg = (
            f"--{what}: {path} has {v.size} values but the scenario has {n} points; "
            "give one value per point, in the order of the scenario file"
        )
        raise InputError(msg)
    return v


def parse_per_point(text: str, n: int, what: str) -> np.ndarray:
    """A constant (``"0.5"``) or a per-point file, as an (N,) array."""
    try:
        return np.full(n, float(text))
    except ValueError:
        return _read_values(Path(text), n, what)


def parse_true_production(text: str, design: np.ndarray) -> np.ndarray:
    """``scale:K`` (K p), ``shift:E`` (p + E) or a per-point file, as an (N,) array."""
    kind, sep, value = text.partition(":")
    if sep and kind in ("scale", "shift"):
        try:
            x = float(value)
        except ValueError as e:
            msg = f"--true-production {text!r}: {kind} needs a number, e.g. {kind}:1.2"
            raise InputError(msg) from e
        return design * x if kind == "scale" else design + x
    if sep and len(kind) > 1 and not Path(text).exists():
        msg = (
            f"--true-production {text!r}: expected scale:K, shift:E or a file with one "
            "production rate per point"
        )
        raise InputError(msg)
    return _read_values(Path(text), design.size, "true-production")


@command("simulate")
def simulate_command(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (.yaml, .yml, .toml, .json).")],
    duration: Annotated[float, typer.Option("--duration", help="Simulated time in seconds.")],
    output: Annotated[Path, typer.Option(
        "--output", "-o", help="Simulation file to write (.json, or .npz for large runs).")],
    solution: Annotated[Path | None, typer.Option(
        "--solution", help="Solution file (JSON), required unless --adaptive. Only each "
                           "robot's name, breakpoints and speed are read, so a hand-written "
                           "speed profile works.")] = None,
    initial_field: Annotated[str, typer.Option(
        "--initial-field", help="Field at t = 0: a constant or a file with one value per "
                                "point (CSV, JSON list, .npy).")] = "0",
    true_production: Annotated[str | None, typer.Option(
        "--true-production", help="Production the field really sees: scale:K, shift:E, or a "
                                  "per-point file (model error).")] = None,
    random_production: Annotated[float | None, typer.Option(
        "--random-production", help="Compound Poisson production with rate scale K: "
                                    "deposits at K·p(q) per second, mean size 1/K.")] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Seed of random production.")] = None,
    samples: Annotated[int, typer.Option(
        "--samples", help="Sample times for max_field (>= 200).")] = 500,
    npz: Annotated[Path | None, typer.Option(
        "--npz", help="Also write the result as a NumPy archive.")] = None,
    snapshots: Annotated[int, typer.Option(
        "--snapshots", help="Keep the whole field at this many evenly spaced times, both ends "
                            "included (for plot --time and animate of any run).")] = 0,
    avoid_collisions: Annotated[bool, typer.Option(
        "--avoid-collisions", help="Run the stop-and-go collision supervisor first.")] = False,
    policy: Annotated[str | None, typer.Option(
        "--policy", help="Supervisor policy with --avoid-collisions: fcfs (default) or "
        "tightest-margin.")] = None,
    from_rest: Annotated[bool, typer.Option(
        "--from-rest", help="Start every robot at rest and ramp up within its acceleration "
                            "limits (default: already in its periodic motion at t = 0).")] = False,
    progress: Annotated[bool | None, typer.Option(
        "--progress/--no-progress", help="Progress bar (default: on for long runs).")] = None,
    adaptive: Annotated[bool, typer.Option(
        "--adaptive", help="Learn the production rate on line from what the robots observe "
        "and re-solve the margin LP every --replan-every laps, starting from --prior "
        "(theory §10).")] = False,
    prior: Annotated[str | None, typer.Option(
        "--prior", help="--adaptive: the robots' initial production estimate, scale:K (K "
        "times the scenario's) or a per-point file.")] = None,
    replan_every: Annotated[float, typer.Option(
        "--replan-every", help="--adaptive: laps (of the slowest robot) between re-plans.")
    ] = 1.0,
    observation_noise: Annotated[float, typer.Option(
        "--observation-noise", help="--adaptive: standard deviation of each observed "
        "field increment (field units).")] = 0.0,
    forgetting: Annotated[float, typer.Option(
        "--forgetting", help="--adaptive: forgetting factor in (0, 1] per re-plan interval.")
    ] = 1.0,
    distributed: Annotated[bool, typer.Option(
        "--distributed", help="--adaptive: every robot estimates from its own observations "
        "and re-plans only its own controller.")] = False,
    warm_start: Annotated[bool, typer.Option(
        "--warm-start", help="--adaptive: re-solve the first-stage margin LP on one HiGHS "
        "model kept between re-plans (only the point rows' bounds change); no second stage.")
    ] = False,
    allow_out_of_limits: Annotated[bool, typer.Option(
        "--ignore-limits", help="Simulate speeds outside the scenario's speed limits "
                                      "with a warning (refused by default).")] = False,
) -> None:
    """Simulate the field exactly, event to event, under the given speed profiles.

    Writes the peak field, the final and per-point peak fields, max_field at the sample
    times and every robot's trajectory (see docs/simulation.md). Exit status 2 for invalid
    input (nothing is written).
    """
    check_number("--duration", duration, low=0.0, low_open=True, unit="s", kind="a time")
    check_number("--random-production", random_production, low=0.0, low_open=True)
    if samples < 200:
        msg = f"--samples must be >= 200 (got {samples})"
        raise InputError(msg)
    check_allocation(f"--samples {samples}", samples * _BYTES_PER_SAMPLE,
                     f"{_BYTES_PER_SAMPLE} B per sample time")
    if snapshots < 0 or snapshots == 1:
        msg = f"--snapshots must be 0 (none) or >= 2 (got {snapshots})"
        raise InputError(msg)
    if seed is not None and random_production is None and not adaptive:
        # Deterministic production has nothing to seed: the seed would be silently ignored.
        msg = f"--seed {seed} needs --random-production K (the production is deterministic)"
        raise InputError(msg)
    if policy is not None and not avoid_collisions:
        msg = f"--policy {policy} needs --avoid-collisions (no supervisor runs without it)"
        raise InputError(msg)
    check_suffix(output, (".json", ".npz"))
    if npz is not None:
        check_suffix(npz, (".npz",), "--npz")
    if from_rest and avoid_collisions:
        msg = (
            "--from-rest cannot be combined with --avoid-collisions yet (the supervisor plans "
            "from the periodic motion); drop one of them"
        )
        raise InputError(msg)
    inputs: dict[str, Path | None] = {
        "scenario file": scenario,
        "--solution": solution,
        "--initial-field": _per_point_file(initial_field),
        "--true-production": (None if true_production is None
                              else _per_point_file(true_production)),
        "--prior": None if prior is None else _per_point_file(prior),
    }
    tp = inputs["--true-production"]
    if tp is not None and not tp.exists() and ":" in str(tp):
        inputs["--true-production"] = None  # a malformed kind:value, reported when parsed
    check_inputs(inputs)
    check_outputs({"--output": output, "--npz": npz}, inputs)

    if adaptive or prior is not None or distributed or warm_start:
        from persimon.cli._adaptive import run_adaptive

        run_adaptive(
            scenario, solution, duration, output, adaptive=adaptive, prior=prior,
            replan_every=replan_every, noise=observation_noise, forgetting=forgetting,
            seed=seed, true_production=true_production, initial_field=initial_field,
            distributed=distributed, warm_start=warm_start,
            conflicting={"--random-production": random_production is not None,
                         "--avoid-collisions": avoid_collisions, "--snapshots": snapshots > 0,
                         "--npz": npz is not None, "--from-rest": from_rest},
        )
        return
    if solution is None:
        msg = "--solution is required (a solution file from persimon solve) unless --adaptive"
        raise InputError(msg)
    from persimon.scenario import load_scenario
    from persimon.sim import simulate, write_simulation

    sc = load_scenario(scenario)
    profiles, motions, sc = _load_profiles(solution, sc)
    _check_limits(sc, profiles, allow_out_of_limits)
    n = int(np.asarray(sc.points.production).size)
    if snapshots:
        per_value = max(_BYTES_PER_SNAPSHOT_VALUE[output.suffix.lower()],
                        _BYTES_PER_SNAPSHOT_VALUE[".json" if npz is None else ".npz"])
        check_allocation(f"--snapshots {snapshots}", float(snapshots) * n * per_value,
                         f"{snapshots} snapshots x {n} points x {per_value} B")
    knots = sum((duration / p.period + 2.0) * len(np.asarray(p.breakpoints))
                for p in profiles.values())
    check_allocation(f"--duration {duration:g}", knots * _BYTES_PER_KNOT,
                     f"{knots:.3g} trajectory knots over {duration:g} s, {_BYTES_PER_KNOT} B each")
    z0 = parse_per_point(initial_field, n, "initial-field")
    p_true = None
    if true_production is not None:
        p_true = parse_true_production(true_production, np.asarray(sc.points.production))
    if random_production is not None:
        p_sum = float(np.sum(p_true if p_true is not None else sc.points.production))
        expected = random_production * p_sum * duration
        if not expected <= _MAX_DEPOSITS:
            msg = (
                f"--random-production {random_production:g}: about {expected:.3g} deposits "
                f"expected over {duration:g} s (K x total production x duration), more than "
                f"{_MAX_DEPOSITS:.0e}; give a smaller K or a shorter --duration"
            )
            raise InputError(msg)
    motion: dict[str, Any] = dict(motions)
    extra: dict[str, dict[str, Any]] = {}
    if avoid_collisions:
        from persimon.avoidance import supervise

        # The supervisor moves each robot by its driven motion (ramps where limited), the same
        # Trajectory code as without avoidance.
        driven = {n: motions[n] if getattr(motions[n], "limited", False) else profiles[n]
                  for n in profiles}
        run = supervise(sc, driven, duration, policy=policy or "fcfs")
        # the supervisor's trajectories span [0, duration], stops included
        motion = dict(run.trajectories)
        for name in motion:
            stops = [
                dataclasses.asdict(s) if dataclasses.is_dataclass(s) else dict(s)
                for s in run.stops.get(name, ())
            ]
            extra[name] = {"stops": stops, "min_distance": run.min_distance.get(name, {})}
    laps = max(duration / p.period for p in motions.values())
    snap_times = np.linspace(0.0, duration, snapshots) if snapshots else None
    show = progress if progress is not None else laps > _PROGRESS_LAPS
    started = time.perf_counter()
    if show:
        from rich.progress import Progress

        with Progress(transient=True) as bar:
            task = bar.add_task("simulating", total=1.0)
            result = simulate(
                sc, motion, duration, initial_field=z0, true_production=p_true,
                random_production=random_production, seed=seed, samples=samples,
                snapshot_times=snap_times, progress=lambda f: bar.update(task, completed=f),
                from_rest=from_rest,
            )
    else:
        result = simulate(
            sc, motion, duration, initial_field=z0, true_production=p_true,
            random_production=random_production, seed=seed, samples=samples,
            snapshot_times=snap_times, from_rest=from_rest,
        )
    elapsed = time.perf_counter() - started
    write_simulation(output, result, robot_extra=extra)
    if npz is not None:
        write_simulation(npz.with_suffix(".npz"), result, robot_extra=extra)
    if avoid_collisions:
        from persimon.report import waiting_warning

        warning = waiting_warning(sc, list(profiles.values()), result)
        if warning:
            typer.echo(f"persimon: warning: {warning}", err=True)
    typer.echo(
        f"simulated {duration:g} s ({_laps_driven(result)}) in {elapsed:.2f} s: peak field "
        f"{result.peak_field:.6g}, final max {float(np.max(result.final_field)):.6g}, "
        f"{result.n_events} point-events; wrote {output}"
    )


def _laps_driven(result: Any) -> str:
    """Laps each robot really drove (waiting included), and its share of time spent waiting.

    From the simulated trajectories themselves: ``(s_end - s_start) / L`` laps, and the time
    inside stops (knot intervals with no progress) over the run. Without any waiting, one
    figure: the most laps any robot drove.
    """
    laps, waits = [], []
    for tr in result.trajectories:
        t, s = np.asarray(tr.t, dtype=np.float64), np.asarray(tr.s, dtype=np.float64)
        laps.append((float(s[-1]) - float(s[0])) / float(tr.length))
        still = np.diff(s) == 0
        waits.append(float(np.sum(np.diff(t)[still])) / max(float(t[-1] - t[0]), 1e-300))
    if max(waits) == 0:
        return f"{max(laps):.1f} laps"
    parts = [
        f"{n} {lp:.1f} laps, {w:.1%} waiting"
        for n, lp, w in zip(result.robot_names, laps, waits, strict=True)
    ]
    return "; ".join(parts)


#: Relative slack on the speed limits: LP solutions meet their bounds to the solver's
#: feasibility tolerance (1e-7 on slowness, HiGHS' default), far inside this.
_LIMIT_RTOL = 1e-6


def _check_limits(scenario: Any, profiles: dict[str, Any], allow: bool) -> None:
    """Refuse (or, with ``allow``, warn about) speeds outside the scenario's limits."""
    problems = []
    for r in scenario.robots:
        prof = profiles.get(str(r.name))
        if prof is None:
            continue
        b = np.asarray(prof.breakpoints, dtype=np.float64)
        v = np.asarray(prof.speed, dtype=np.float64)
        lo, hi = r.speed.cell_bounds(np.clip(b, 0.0, float(r.speed.length)))
        over = np.flatnonzero((v > hi * (1 + _LIMIT_RTOL)) | (v < lo * (1 - _LIMIT_RTOL)))
        if over.size:
            j = int(over[0])
            problems.append(
                f"{r.name} drives {v[j]:.6g} m/s on [{b[j]:g}, {b[j + 1]:g}] m outside its "
                f"limits [{lo[j]:.6g}, {hi[j]:.6g}] m/s ({over.size} cells)"
            )
    if not problems:
        return
    text = "; ".join(problems)
    if not allow:
        msg = (f"--solution: speeds outside the scenario's limits: {text}; fix the solution, or "
               "pass --ignore-limits to simulate it anyway")
        raise InputError(msg)
    typer.echo(f"persimon: warning: simulating speeds outside the limits: {text}", err=True)


def _load_profiles(path: Path, scenario: Any) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """Cell profiles and driven motions (with acceleration ramps) by robot name, and the
    scenario with the solution's start positions (a synchronised plan's phases, theory §12)."""
    from persimon.controllers import load_solution, with_solution_starts

    sol = load_solution(path, scenario)
    return (
        {str(r.name): r.profile for r in sol.robots},
        {str(r.name): r.motion for r in sol.robots},
        with_solution_starts(scenario, sol),
    )
