"""The solution object and its JSON file (format in docs/solution.md)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon._arrays import frozen_or_none
from persimon._io import atomic_write, write_json
from persimon.controllers._highs import Status
from persimon.errors import InputError, SolutionFileError
from persimon.motion import DrivableProfile, SpeedProfile

__all__ = [
    "ConstantSpeedComparison",
    "RobotSolution",
    "Solution",
    "load_solution",
    "with_solution_starts",
    "write_solution",
    "write_speed_csv",
    "write_trajectory_csv",
]

FloatArray = NDArray[np.float64]
FORMAT = "persimon-solution"
VERSION = 1


@dataclass(frozen=True, eq=False)
class RobotSolution:
    """One robot's controller.

    Attributes
    ----------
    name : str
    path_length : float
        ``L_r`` (m).
    profile : SpeedProfile
        The executed piecewise-constant speed (m/s); for a smooth basis, its fine rendering.
    period : float
        ``T_r`` (s) of ``profile``.
    basis : dict
        ``kind``, ``count``, ``degree``, ``merge_tolerance`` of the basis used.
    coefficients : ndarray or None
        Slowness coefficients ``α_j`` (s/m) of a smooth basis (None for cells).
    knots : ndarray or None
        The uniform knots of a smooth basis (m).
    max_accel, max_decel : ndarray, shape (J,), or None
        Acceleration and braking limits per cell of ``profile`` (m/s², ``inf``: none); with
        them the robot drives :attr:`motion`, the drivable version of ``profile``. A
        :class:`DrivableProfile` given as ``profile`` sets both (and ``period`` is its own).
    start : float or None
        Arc length (m) at t = 0 that the plan was made for (synchronised schedules); None: the
        scenario's start.
    laps_per_period : int or None
        Laps per common period (synchronised schedules).
    """

    name: str
    path_length: float
    profile: SpeedProfile
    period: float
    basis: dict[str, Any] = field(default_factory=dict)
    coefficients: FloatArray | None = None
    knots: FloatArray | None = None
    max_accel: FloatArray | None = None
    max_decel: FloatArray | None = None
    start: float | None = None
    laps_per_period: int | None = None

    def __post_init__(self) -> None:
        prof: Any = self.profile
        if isinstance(prof, DrivableProfile):
            object.__setattr__(self, "profile", prof.profile)
            object.__setattr__(self, "max_accel", prof.max_accel)
            object.__setattr__(self, "max_decel", prof.max_decel)
        object.__setattr__(self, "coefficients", frozen_or_none(self.coefficients))
        object.__setattr__(self, "knots", frozen_or_none(self.knots))
        object.__setattr__(self, "basis", dict(self.basis))
        object.__setattr__(self, "max_accel", frozen_or_none(self.max_accel))
        object.__setattr__(self, "max_decel", frozen_or_none(self.max_decel))
        if isinstance(prof, DrivableProfile):
            object.__setattr__(self, "period", prof.period)

    @property
    def motion(self) -> DrivableProfile:
        """The motion the robot drives: ``profile`` with its acceleration ramps (if limited)."""
        return DrivableProfile(self.profile, self.max_accel, self.max_decel)

    @property
    def limited(self) -> bool:
        """True if an acceleration or braking limit applies (the speed is continuous)."""
        return any(
            a is not None and bool(np.any(np.isfinite(a))) for a in (self.max_accel, self.max_decel)
        )


@dataclass(frozen=True, eq=False)
class ConstantSpeedComparison:
    """The same figures for every robot at ``v = v_max`` everywhere."""

    stability_margin: float
    predicted_max_field: float | None
    periods: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "periods", frozen_or_none(self.periods))


@dataclass(frozen=True, eq=False)
class Solution:
    """Result of :func:`persimon.controllers.solve`.

    Attributes
    ----------
    objective : str
        ``"margin"`` or ``"minmax"``.
    status : Status
        ``OPTIMAL`` only if the LP solved AND the recomputation from the speeds agreed.
    stability_margin : float
        ``min_q Σ_r c_r τ_r/T_r − p`` recomputed from the profiles (field units / s).
    predicted_max_field : float or None
        minmax: the steady-state peak recomputed by exact simulation of one lap; else None.
    robots : tuple of RobotSolution
    slack : ndarray, shape (N,)
        Tolerable production error per point (field units / s).
    binding : ndarray of int
        Points whose slack is within tolerance of the margin.
    constant_speed : ConstantSpeedComparison or None
    message : str
        Human-readable status detail (the diagnosis when not optimal).
    infeasible_points : tuple of int
        Points that cannot be stabilised (status INFEASIBLE).
    lp_objective : float
        The LP's own optimum (``B*`` or ``Z̄*``) before recomputation.
    stats : dict
        Solver statistics (seconds, rounds, rows used, iterations).
    schedule : str
        ``"independent"`` (every robot its own period) or ``"synchronised"`` (one common
        period, phases planned; theory §12).
    period : float or None
        The common period ``T`` (s) of a synchronised plan.
    """

    objective: str
    status: Status
    stability_margin: float
    predicted_max_field: float | None
    robots: tuple[RobotSolution, ...]
    slack: FloatArray
    binding: NDArray[np.intp]
    constant_speed: ConstantSpeedComparison | None = None
    message: str = ""
    infeasible_points: tuple[int, ...] = ()
    lp_objective: float = float("nan")
    min_margin: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict)
    schedule: str = "independent"
    period: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "slack", frozen_or_none(self.slack))
        b = np.array(self.binding, dtype=np.intp, copy=True)
        b.setflags(write=False)
        object.__setattr__(self, "binding", b)
        object.__setattr__(self, "robots", tuple(self.robots))
        object.__setattr__(self, "infeasible_points", tuple(int(i) for i in self.infeasible_points))
        object.__setattr__(self, "stats", dict(self.stats))

    @property
    def profiles(self) -> tuple[SpeedProfile, ...]:
        """The cell profile of every robot, in order (see :attr:`motions` for the driven one)."""
        return tuple(r.profile for r in self.robots)

    @property
    def motions(self) -> tuple[DrivableProfile, ...]:
        """The motion every robot drives (cell speeds with their acceleration ramps)."""
        return tuple(r.motion for r in self.robots)

    def plot(self, ax: Any = None, *, scenario: Any = None, robot: int | str = 0) -> Any:
        """Speed against arc length; returns the artists.

        Without ``scenario``: a step plot of every robot's ``v(s)`` on ``ax``. With it: the full
        speed figure of one ``robot`` (path coloured by speed and ``v(s)`` with its limits) from
        :func:`persimon.plotting.plot_speed_profile`. matplotlib is imported here, not at
        module import; ``plt.show()`` is never called.
        """
        if scenario is not None:
            from persimon.plotting import plot_speed_profile

            return plot_speed_profile(scenario, self, robot, ax)
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure(layout="constrained").add_subplot()
        artists = []
        for r in self.robots:
            b, v = r.profile.breakpoints, r.profile.speed
            artists += ax.step(b, np.append(v, v[-1]), where="post", label=r.name)
        ax.set_xlabel("arc length s (m)")
        ax.set_ylabel("speed v(s) (m/s)")
        ax.set_title(f"{self.objective}: margin {self.stability_margin:.4g} field units/s")
        ax.legend()
        return artists

    def to_dict(self) -> dict[str, Any]:
        """The JSON document of docs/solution.md."""
        cs = self.constant_speed
        return {
            "format": FORMAT,
            "version": VERSION,
            "objective": self.objective,
            "schedule": self.schedule,
            "period": self.period,
            "status": self.status.value,
            "message": self.message,
            "stability_margin": self.stability_margin,
            "predicted_max_field": self.predicted_max_field,
            "min_margin": self.min_margin,
            # worst-case stop time per lap the margin was planned and verified with (theory §5)
            "waiting_per_lap": self.stats.get("waiting_per_lap"),
            "lp_objective": self.lp_objective,
            "robots": [
                {
                    "name": r.name,
                    "path_length": r.path_length,
                    "period": r.period,
                    "min_speed": float(np.min(r.profile.speed)),
                    "max_speed": float(np.max(r.profile.speed)),
                    "basis": r.basis,
                    "breakpoints": r.profile.breakpoints,
                    "speed": r.profile.speed,
                    "coefficients": r.coefficients,
                    "knots": r.knots,
                    **_accel_fields(r),
                    "start": r.start,
                    "laps_per_period": r.laps_per_period,
                }
                for r in self.robots
            ],
            "slack": self.slack,
            "binding_points": self.binding,
            "infeasible_points": list(self.infeasible_points),
            "constant_speed": None
            if cs is None
            else {
                "stability_margin": cs.stability_margin,
                "predicted_max_field": cs.predicted_max_field,
                "periods": cs.periods,
            },
            "stats": self.stats,
        }


def _accel_fields(r: RobotSolution) -> dict[str, Any]:
    """``max_accel``/``max_decel`` per cell (``null`` where unlimited) and the peaks used."""
    if not r.limited:
        return {}
    m = r.motion

    def cells(a: FloatArray) -> list[float | None]:
        return [float(x) if np.isfinite(x) else None for x in a]

    return {
        "max_accel": cells(m.max_accel),
        "max_decel": cells(m.max_decel),
        "peak_accel": m.peak_accel,
        "peak_decel": m.peak_decel,
    }


def _read_accel(path: Any, i: int, rd: dict[str, Any], key: str, cells: int) -> FloatArray | None:
    v = rd.get(key)
    if v is None:
        return None
    if not isinstance(v, list) or len(v) != cells:
        raise _fail(path, f"robots[{i}].{key}", f"a list of {cells} accelerations (m/s²)", v)
    out = np.full(cells, np.inf)
    for j, x in enumerate(v):
        if x is None:
            continue
        number = isinstance(x, int | float) and not isinstance(x, bool)
        if not (number and x > 0 and math.isfinite(x)):
            raise _fail(path, f"robots[{i}].{key}[{j}]", "an acceleration > 0 m/s² or null", x)
        out[j] = float(x)
    return out


def write_solution(solution: Solution, path: str | os.PathLike[str]) -> Path:
    """Write ``solution`` as JSON atomically (nothing is written on error)."""
    return write_json(path, solution.to_dict())


def _fail(path: Any, where: str, expected: str, got: Any) -> SolutionFileError:
    return SolutionFileError(f"{path}: {where} must be {expected} (got {got!r})")


def load_solution(path: str | os.PathLike[str], scenario: Any = None) -> Solution:
    """Read a solution file; only ``robots[i].name/breakpoints/speed`` are required.

    With ``scenario`` (a Scenario or ControlProblem), robot names must match the scenario's in
    order, breakpoints must end at that robot's path length (1e-6 relative) and the margin and
    slack are recomputed from the speeds.

    Raises
    ------
    SolutionFileError
        With the field path (``robots[1].speed[3]``) of the first problem found.
    """
    from persimon._io import read_input_text
    from persimon.errors import InputError

    try:
        # Bounded read: a link to /dev/zero or a huge file is refused at once (docs/limits.md).
        doc = json.loads(read_input_text(path, "solution file"))
    except InputError as e:
        raise SolutionFileError(str(e)) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        msg = f"{path}: cannot read a JSON solution file ({e})"
        raise SolutionFileError(msg) from e
    if not isinstance(doc, dict) or not isinstance(doc.get("robots"), list) or not doc["robots"]:
        raise _fail(
            path,
            "robots",
            "a non-empty list of robots",
            type(doc.get("robots") if isinstance(doc, dict) else doc).__name__,
        )
    robots = []
    for i, rd in enumerate(doc["robots"]):
        if not isinstance(rd, dict):
            raise _fail(path, f"robots[{i}]", "an object", rd)
        name = rd.get("name")
        if not isinstance(name, str) or not name:
            raise _fail(path, f"robots[{i}].name", "a non-empty string", name)
        for key in ("breakpoints", "speed"):
            v = rd.get(key)
            if not isinstance(v, list):
                raise _fail(path, f"robots[{i}].{key}", "a list of numbers", v)
            for j, x in enumerate(v):
                # Name the element: the whole list can be thousands of numbers long.
                if not isinstance(x, int | float) or isinstance(x, bool):
                    raise _fail(path, f"robots[{i}].{key}[{j}]", "a number", x)
        speed = np.asarray(rd["speed"], dtype=np.float64)
        bad = np.flatnonzero(~(np.isfinite(speed) & (speed > 0)))
        if bad.size:
            raise _fail(
                path, f"robots[{i}].speed[{int(bad[0])}]", "a speed > 0 m/s", float(speed[bad[0]])
            )
        try:
            prof = SpeedProfile(rd["breakpoints"], speed)
        except InputError as e:
            msg = f"{path}: robots[{i}]: {e}"
            raise SolutionFileError(msg) from e
        coef = rd.get("coefficients")
        knots = rd.get("knots")
        start = rd.get("start")
        if start is not None and not (
            isinstance(start, int | float) and not isinstance(start, bool)
            and math.isfinite(start) and start >= 0
        ):
            raise _fail(path, f"robots[{i}].start", "an arc length >= 0 m or null", start)
        laps = rd.get("laps_per_period")
        if laps is not None and not (isinstance(laps, int) and not isinstance(laps, bool)
                                     and laps >= 1):
            raise _fail(path, f"robots[{i}].laps_per_period", "an integer >= 1 or null", laps)
        acc = _read_accel(path, i, rd, "max_accel", prof.speed.size)
        dec = _read_accel(path, i, rd, "max_decel", prof.speed.size)
        motion = DrivableProfile(prof, acc, dec)
        robots.append(
            RobotSolution(
                name,
                prof.length,
                prof,
                motion.period,
                dict(rd.get("basis") or {}),
                coef,
                knots,
                acc,
                dec,
                start=None if start is None else float(start) % prof.length,
                laps_per_period=laps,
            )
        )
    n_pts = len(doc.get("slack") or [])
    slack = np.asarray(doc.get("slack") or [], dtype=np.float64)
    margin = doc.get("stability_margin")
    waiting = doc.get("waiting_per_lap")
    if waiting is not None and not (
        isinstance(waiting, dict)
        and all(
            isinstance(w, int | float) and not isinstance(w, bool) and math.isfinite(w) and w >= 0
            for w in waiting.values()
        )
    ):
        raise _fail(path, "waiting_per_lap", "an object of robot name -> seconds >= 0", waiting)
    if scenario is not None:
        from persimon.controllers._problem import ControlProblem
        from persimon.controllers._verify import point_slack, stability_margin

        problem = (
            scenario
            if isinstance(scenario, ControlProblem)
            else ControlProblem.from_scenario(scenario)
        )
        names = [r.name for r in problem.robots]
        if [r.name for r in robots] != names:
            raise _fail(
                path,
                "robots[*].name",
                f"the scenario's robots in order {names}",
                [r.name for r in robots],
            )
        for i, (rs, rp) in enumerate(zip(robots, problem.robots, strict=True)):
            if abs(rs.path_length - rp.length) > 1e-6 * rp.length:
                raise _fail(
                    path,
                    f"robots[{i}].breakpoints[-1]",
                    f"the path length {rp.length:.9g} m",
                    rs.path_length,
                )
        fixed = []
        for rs, rp in zip(robots, problem.robots, strict=True):
            b = np.array(rs.profile.breakpoints)
            b[-1] = rp.length
            prof = SpeedProfile(b, rs.profile.speed)
            motion = DrivableProfile(prof, rs.max_accel, rs.max_decel)
            fixed.append(
                RobotSolution(
                    rs.name,
                    rp.length,
                    prof,
                    motion.period,
                    rs.basis,
                    rs.coefficients,
                    rs.knots,
                    rs.max_accel,
                    rs.max_decel,
                    start=rs.start,
                    laps_per_period=rs.laps_per_period,
                )
            )
        robots = fixed
        if waiting is not None and set(waiting) - set(names):
            raise _fail(path, "waiting_per_lap", f"keys among {names}", sorted(waiting))
        # Recomputed as `solve` verifies: the cell speeds when no robot has an acceleration
        # limit, every robot's drivable motion otherwise (DrivableProfile's times agree with
        # SpeedProfile's to rounding, not bit for bit: so the file's margin comes back to the
        # last digit).
        limited = any(r.limited for r in robots)
        drives = [r.motion if limited else r.profile for r in robots]
        slack = point_slack(problem, drives, waiting)
        margin = stability_margin(problem, drives, waiting)
        n_pts = slack.size
    try:
        status = Status(doc.get("status", "optimal"))
    except ValueError:
        status = Status.ERROR
    binding = doc.get("binding_points") or []
    schedule = doc.get("schedule", "independent")
    if schedule not in ("independent", "synchronised"):
        raise _fail(path, "schedule", "'independent' or 'synchronised'", schedule)
    period = doc.get("period")
    if period is not None and not (
        isinstance(period, int | float) and not isinstance(period, bool)
        and math.isfinite(period) and period > 0
    ):
        raise _fail(path, "period", "a time > 0 s or null", period)
    return Solution(
        objective=str(doc.get("objective", "margin")),
        status=status,
        stability_margin=float("nan") if margin is None else float(margin),
        predicted_max_field=doc.get("predicted_max_field"),
        robots=tuple(robots),
        slack=slack if slack.size == n_pts else np.zeros(0),
        binding=np.asarray(binding, dtype=np.intp),
        message=str(doc.get("message", "")),
        stats={} if waiting is None else {"waiting_per_lap": dict(waiting)},
        schedule=str(schedule),
        period=None if period is None else float(period),
    )


def with_solution_starts(scenario: Any, solution: Solution | None) -> Any:
    """The scenario with each robot's ``start`` replaced by the solution's, where it has one.

    A synchronised plan (theory §12) is only conflict-free and only has its certified peak from
    the start positions it was planned for; every consumer of a solution (simulate, animate,
    report, run) runs from these.
    """
    if solution is None or all(r.start is None for r in solution.robots):
        return scenario
    import dataclasses

    robots = tuple(
        rob if rs.start is None else dataclasses.replace(rob, start=float(rs.start))
        for rob, rs in zip(scenario.robots, solution.robots, strict=True)
    )
    # Coverage depends on paths and footprints only; keep the cached arcs.
    out = dataclasses.replace(scenario, robots=robots)
    if getattr(scenario, "_coverage", None) is not None:
        object.__setattr__(out, "_coverage", scenario._coverage)
    return out


def _writer(text: str) -> Callable[[Path], None]:
    def write(p: Path) -> None:
        p.write_text(text, encoding="utf-8")

    return write


def write_speed_csv(solution: Solution, directory: str | os.PathLike[str]) -> list[Path]:
    """``<robot>_speed.csv`` per robot: ``s_start, s_end, speed`` (m, m, m/s)."""
    out = []
    for r in solution.robots:
        b, v = r.profile.breakpoints, r.profile.speed
        lines = ["s_start,s_end,speed"] + [
            f"{b[j]:.12g},{b[j + 1]:.12g},{v[j]:.12g}" for j in range(v.size)
        ]
        text = "\n".join(lines) + "\n"
        out.append(atomic_write(Path(directory) / f"{r.name}_speed.csv", _writer(text)))
    return out


def write_trajectory_csv(
    solution: Solution,
    paths: list[Any],
    starts: list[float],
    rate_hz: float,
    directory: str | os.PathLike[str],
) -> list[Path]:
    """``<robot>_trajectory.csv``: ``t, x, y, heading, speed`` sampled at ``rate_hz`` for one lap.

    ``t`` in s from leaving ``start``; ``x, y`` in m; ``heading`` in rad; ``speed`` in m/s.
    """
    if not (rate_hz > 0 and np.isfinite(rate_hz)):
        msg = f"--trajectory-rate must be a rate > 0 Hz (got {rate_hz})"
        raise InputError(msg)
    out = []
    for r, path, start in zip(solution.robots, paths, starts, strict=True):
        if path is None:
            msg = f"robot {r.name}: no path available to export a trajectory"
            raise InputError(msg)
        motion = r.motion  # the drivable motion: speeds ramp where acceleration is limited
        T = motion.period
        t = np.arange(0.0, T, 1.0 / rate_hz)
        s = motion.position_after(t, start)
        xy = np.asarray(path.point_at(s))
        head = np.asarray(path.heading_at(s))
        v = motion.speed_at(s)
        rows = np.column_stack((t, xy[:, 0], xy[:, 1], head, v))
        text = (
            "t,x,y,heading,speed\n"
            + "\n".join(",".join(f"{x:.9g}" for x in row) for row in rows)
            + "\n"
        )
        out.append(atomic_write(Path(directory) / f"{r.name}_trajectory.csv", _writer(text)))
    return out
