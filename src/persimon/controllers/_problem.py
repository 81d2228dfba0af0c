"""The control problem as arrays: what the LPs need and nothing else."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import frozen
from persimon.controllers._overlap import ArcsLike
from persimon.errors import InputError

__all__ = ["BASIS_KINDS", "ControlProblem", "RobotProblem", "accel_limited", "limited_robots"]

FloatArray = NDArray[np.float64]

#: The bases of theory §3 that :func:`persimon.controllers.build_basis` knows.
BASIS_KINDS = ("rectangular", "aligned", "bspline")


def _frozen(a: ArrayLike, ndim: int = 1) -> FloatArray:
    out = frozen(a)
    if out.ndim != ndim:
        msg = f"expected a {ndim}-d array (got shape {out.shape})"
        raise InputError(msg)
    return out


@dataclass(frozen=True, eq=False)
class RobotProblem:
    """One robot's share of the problem: its coverage arcs, consumption, limits and basis.

    Parameters
    ----------
    name : str
        Robot name (used in messages and files).
    arcs : CoverageArcs
        ``F_r(q)`` for every point (any object with ``length``, ``n_points``, ``indptr``,
        ``start``, ``end`` as in :class:`persimon.geometry.CoverageArcs`).
    consumption : array_like, shape (N,)
        ``c_r(q) > 0`` in field units per second.
    limit_breakpoints : array_like, shape (K + 1,)
        Pieces of the speed limits, from 0 to ``L`` (metres).
    v_min, v_max : array_like, shape (K,)
        Speed limits on each piece, m/s, ``0 <= v_min <= v_max``, ``v_max > 0`` finite.
    basis : str
        ``"rectangular"``, ``"aligned"`` or ``"bspline"``.
    count : int
        Number of cells (rectangular) or basis functions (bspline); ignored for aligned.
    degree : int
        B-spline degree (bspline only).
    merge_tolerance : float
        Aligned cells shorter than this (metres) are merged into a neighbour.
    path : ClosedPath, optional
        The path itself, only needed to export trajectories.
    start : float
        Start position along the path (metres), for trajectories.
    index : int
        Position of the robot in the scenario (for field paths such as ``robots[1]``).
    max_accel, max_decel : array_like, shape (K,), optional
        Acceleration and braking limits on each limit piece, m/s² (``inf``: none); with a
        finite one the plan is drivable (``controllers/_accel.py``).
    """

    name: str
    arcs: ArcsLike
    consumption: FloatArray
    limit_breakpoints: FloatArray
    v_min: FloatArray
    v_max: FloatArray
    basis: str = "rectangular"
    count: int = 100
    degree: int = 3
    merge_tolerance: float = 1e-6
    path: Any = None
    start: float = 0.0
    index: int = 0
    max_accel: FloatArray | None = None
    max_decel: FloatArray | None = None

    def __post_init__(self) -> None:
        where = f"robots[{self.index}]"
        L = float(self.arcs.length)
        c = _frozen(self.consumption)
        b = _frozen(self.limit_breakpoints)
        lo = _frozen(self.v_min)
        hi = _frozen(self.v_max)
        if c.shape != (int(self.arcs.n_points),):
            msg = (
                f"{where}.consumption must have one value per point, {self.arcs.n_points} "
                f"(got {c.size})"
            )
            raise InputError(msg)
        if b.size < 2 or b[0] != 0.0 or np.any(np.diff(b) <= 0) or abs(b[-1] - L) > 1e-9 * L:
            msg = (
                f"{where}.speed breakpoints must increase strictly from 0 to the path length "
                f"{L:.6g} m (got {b.tolist()[:4]}...)"
            )
            raise InputError(msg)
        b = b.copy()
        b[-1] = L
        b.setflags(write=False)
        if lo.shape != (b.size - 1,) or hi.shape != lo.shape:
            msg = f"{where}.speed needs one min and one max per piece ({b.size - 1})"
            raise InputError(msg)
        if np.any(~np.isfinite(hi)) or np.any(hi <= 0) or np.any(lo < 0) or np.any(lo > hi):
            msg = (
                f"{where}.speed limits must satisfy 0 <= min <= max < inf with max > 0 "
                f"(got min {lo.tolist()}, max {hi.tolist()})"
            )
            raise InputError(msg)
        # c = 0 is a robot that does not serve that point (the scenario file allows it): its
        # coverage there is simply not counted.
        if np.any(c < 0) or not np.all(np.isfinite(c)):
            i = int(np.flatnonzero(~(np.isfinite(c) & (c >= 0)))[0])
            msg = f"{where}.consumption[{i}] must be >= 0 (got {c[i]})"
            raise InputError(msg)
        if self.basis not in BASIS_KINDS:
            msg = f"{where}.basis.kind must be one of {', '.join(BASIS_KINDS)} (got {self.basis!r})"
            raise InputError(msg)
        if self.basis != "aligned" and int(self.count) < 1:
            msg = f"{where}.basis.count must be >= 1 (got {self.count})"
            raise InputError(msg)
        object.__setattr__(self, "consumption", c)
        object.__setattr__(self, "limit_breakpoints", b)
        object.__setattr__(self, "v_min", lo)
        object.__setattr__(self, "v_max", hi)
        object.__setattr__(self, "count", int(self.count))
        object.__setattr__(self, "degree", int(self.degree))
        object.__setattr__(self, "merge_tolerance", float(self.merge_tolerance))
        object.__setattr__(self, "start", float(self.start))
        for name in ("max_accel", "max_decel"):
            value = getattr(self, name)
            arr = np.full(lo.size, np.inf) if value is None else _frozen(value)
            if arr.shape != lo.shape or np.any(np.isnan(arr)) or np.any(arr <= 0):
                msg = f"{where}.speed.{name} needs one value > 0 m/s² per piece ({lo.size})"
                raise InputError(msg)
            object.__setattr__(self, name, frozen(arr))

    @property
    def length(self) -> float:
        """Path length ``L_r`` in metres."""
        return float(self.arcs.length)

    @classmethod
    def constant_limits(
        cls,
        name: str,
        arcs: ArcsLike,
        consumption: ArrayLike,
        v_min: float,
        v_max: float,
        **kwargs: Any,
    ) -> RobotProblem:
        """A robot with the same speed limits everywhere on its path."""
        L = float(arcs.length)
        return cls(
            name,
            arcs,
            np.asarray(consumption, dtype=np.float64),
            np.array([0.0, L]),
            np.array([float(v_min)]),
            np.array([float(v_max)]),
            **kwargs,
        )


@dataclass(frozen=True, eq=False)
class ControlProblem:
    """Everything the LPs of theory §4 need, as arrays.

    Parameters
    ----------
    production : array_like, shape (N,)
        ``p(q) >= 0`` in field units per second.
    robots : tuple of RobotProblem
        One entry per robot, all over the same ``N`` points.
    xy : array_like, shape (N, 2), optional
        Point positions in metres, only used to name points in messages.
    waiting : array_like, shape (n,), optional
        Worst-case stop time per lap ``Δ_r`` (s) of each robot (collision avoidance, theory
        §5); every lap may last up to ``T_r + Δ_r``. Default zeros.
    """

    production: FloatArray
    robots: tuple[RobotProblem, ...]
    xy: FloatArray | None = field(default=None)
    waiting: FloatArray | None = field(default=None)

    def __post_init__(self) -> None:
        p = _frozen(self.production)
        if not self.robots:
            msg = "robots must list at least one robot (got none)"
            raise InputError(msg)
        if np.any(p < 0) or not np.all(np.isfinite(p)):
            i = int(np.flatnonzero(~(np.isfinite(p) & (p >= 0)))[0])
            msg = f"points.production[{i}] must be finite and >= 0 (got {p[i]})"
            raise InputError(msg)
        for r in self.robots:
            if int(r.arcs.n_points) != p.size:
                msg = (
                    f"robots[{r.index}] covers {r.arcs.n_points} points but there are "
                    f"{p.size} productions"
                )
                raise InputError(msg)
        object.__setattr__(self, "production", p)
        object.__setattr__(self, "robots", tuple(self.robots))
        if self.xy is not None:
            object.__setattr__(self, "xy", _frozen(self.xy, ndim=2))
        w = _frozen(np.zeros(len(self.robots)) if self.waiting is None else self.waiting)
        if w.shape != (len(self.robots),) or not np.all(np.isfinite(w) & (w >= 0)):
            msg = (
                f"waiting per lap needs one finite time >= 0 s per robot, "
                f"{len(self.robots)} (got {w.tolist()})"
            )
            raise InputError(msg)
        object.__setattr__(self, "waiting", w)

    @property
    def n_points(self) -> int:
        """Number of points ``N``."""
        return int(self.production.size)

    def point_label(self, i: int) -> str:
        """``points[i] (x, y)`` for messages."""
        if self.xy is None:
            return f"points[{i}]"
        x, y = self.xy[i]
        return f"points[{i}] ({x:.6g}, {y:.6g})"

    @classmethod
    def from_scenario(
        cls,
        scenario: Any,
        *,
        basis: str | None = None,
        count: int | None = None,
        degree: int | None = None,
    ) -> ControlProblem:
        """Build the problem from a :class:`persimon.scenario.Scenario`.

        ``basis``, ``count`` and ``degree`` override every robot's ``basis`` settings.
        """
        # The overrides are checked here, where they can be named as options: the per-robot
        # checks below would blame the scenario file's robots[i].basis for them.
        if basis is not None and basis not in BASIS_KINDS:
            msg = f"basis (--basis) must be one of {', '.join(BASIS_KINDS)} (got {basis!r})"
            raise InputError(msg)
        if degree is not None and not 0 <= int(degree) <= 5:
            msg = f"degree (--degree) must be an integer from 0 to 5 (got {degree})"
            raise InputError(msg)
        arcs_all = scenario.coverage()
        robots = []
        for i, (robot, arcs) in enumerate(zip(scenario.robots, arcs_all, strict=True)):
            spec = robot.basis
            kind = str(basis if basis is not None else spec.kind)
            if kind != "aligned" and count is None and spec.count is None:
                # An aligned basis in the file has no count; one cannot be made up silently.
                msg = (
                    f"basis {kind} for robots[{i}] ({robot.name}) needs a number of cells / "
                    f"basis functions: robots[{i}].basis is {spec.kind} without a count; "
                    "give --count N (count= in the library)"
                )
                raise InputError(msg)
            robots.append(
                RobotProblem(
                    name=str(robot.name),
                    arcs=arcs,
                    consumption=np.asarray(robot.consumption, dtype=np.float64),
                    limit_breakpoints=np.asarray(robot.speed.breakpoints, dtype=np.float64),
                    v_min=np.asarray(robot.speed.v_min, dtype=np.float64),
                    v_max=np.asarray(robot.speed.v_max, dtype=np.float64),
                    basis=kind,
                    count=int(count if count is not None else (spec.count or 1)),
                    degree=int(degree if degree is not None else getattr(spec, "degree", 3)),
                    merge_tolerance=float(getattr(spec, "merge_tolerance", 1e-6)),
                    path=robot.path,
                    start=float(getattr(robot, "start", 0.0)),
                    index=i,
                    max_accel=np.asarray(robot.speed.max_accel, dtype=np.float64),
                    max_decel=np.asarray(robot.speed.max_decel, dtype=np.float64),
                )
            )
        return cls(
            np.asarray(scenario.points.production, dtype=np.float64),
            tuple(robots),
            np.asarray(scenario.points.xy, dtype=np.float64),
        )


def limited_robots(problem: ControlProblem) -> list[str]:
    """Names of the robots with a finite acceleration or braking limit, in order."""
    return [
        r.name
        for r in problem.robots
        if r.max_accel is not None
        and r.max_decel is not None
        and (np.any(np.isfinite(np.asarray(r.max_accel)))
             or np.any(np.isfinite(np.asarray(r.max_decel))))
    ]


def accel_limited(problem: ControlProblem) -> bool:
    """True if any robot has a finite acceleration or braking limit (the drivable SLP of
    ``_accel`` then refines the plan)."""
    return bool(limited_robots(problem))
