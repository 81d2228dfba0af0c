"""The frozen scenario model: what the rest of persimon works with."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from persimon._arrays import frozen
from persimon.errors import ScenarioError
from persimon.scenario._robot_models import QuadrotorModel, UnicycleModel
from persimon.scenario._speed import SpeedLimits

if TYPE_CHECKING:
    from persimon.geometry import ClosedPath, CoverageArcs

__all__ = ["AvoidanceSettings", "BasisSpec", "Points", "Robot", "Scenario"]

FloatArray = NDArray[np.float64]
BasisKind = Literal["rectangular", "aligned", "bspline"]


@dataclass(frozen=True, eq=False)
class Points:
    """Points of interest and their production rates.

    Parameters
    ----------
    xy : array_like, shape (N, 2)
        Positions in metres; point ``i`` is ``points[i]`` in messages (its index in the file).
    production : array_like, shape (N,)
        Production rate ``p(q) >= 0`` in field units per second.

    Examples
    --------
    >>> pts = Points([[0.0, 0.0], [1.0, 2.0]], [0.1, 0.0])
    >>> len(pts), pts.label(1)
    (2, 'points[1] (1, 2)')
    """

    xy: FloatArray
    production: FloatArray

    def __post_init__(self) -> None:
        xy = frozen(self.xy)
        p = frozen(self.production)
        if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] < 1:
            msg = f"points.xy must have shape (N, 2) with N >= 1 (got shape {xy.shape})"
            raise ScenarioError(msg)
        if p.shape != (xy.shape[0],):
            msg = f"points.production must have one value per point, {xy.shape[0]} (got {p.size})"
            raise ScenarioError(msg)
        if not np.all(np.isfinite(xy)):
            i = int(np.flatnonzero(~np.all(np.isfinite(xy), axis=1))[0])
            msg = f"points[{i}]: coordinates must be finite numbers (got {xy[i].tolist()})"
            raise ScenarioError(msg)
        bad = ~(np.isfinite(p) & (p >= 0))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            msg = (
                f"points.production[{i}]: must be a finite rate >= 0 field units/s at "
                f"points[{i}] ({xy[i, 0]:g}, {xy[i, 1]:g}) (got {p[i]:g})"
            )
            raise ScenarioError(msg)
        object.__setattr__(self, "xy", xy)
        object.__setattr__(self, "production", p)

    def __len__(self) -> int:
        return int(self.xy.shape[0])

    def label(self, i: int) -> str:
        """``points[i] (x, y)``: how messages name point ``i``."""
        x, y = self.xy[i]
        return f"points[{i}] ({x:g}, {y:g})"


@dataclass(frozen=True)
class BasisSpec:
    """Which basis the controllers parametrise the slowness ``1/v(s)`` with (theory §3).

    Parameters
    ----------
    kind : {"rectangular", "aligned", "bspline"}
        ``rectangular``: ``count`` equal cells; ``aligned``: cells cut at every coverage arc
        endpoint (optimal over all controllers); ``bspline``: ``count`` periodic B-splines of
        ``degree``.
    count : int or None
        Number of basis functions (``rectangular``, ``bspline``); None for ``aligned``.
    degree : int
        B-spline degree (used by ``bspline`` only), default 3.
    merge_tolerance : float
        Arc endpoints closer than this are one cut (``aligned`` only), metres, default 1e-6.
    """

    kind: BasisKind = "rectangular"
    count: int | None = 40
    degree: int = 3
    merge_tolerance: float = 1e-6

    def __post_init__(self) -> None:
        if self.kind not in ("rectangular", "aligned", "bspline"):
            msg = f"basis.kind must be rectangular, aligned or bspline (got {self.kind!r})"
            raise ScenarioError(msg)
        if self.kind != "aligned" and (self.count is None or self.count < 1):
            msg = f"basis.count must be an integer >= 1 for kind {self.kind!r} (got {self.count})"
            raise ScenarioError(msg)


@dataclass(frozen=True)
class AvoidanceSettings:
    """Team-level collision-avoidance settings (theory §5).

    Parameters
    ----------
    safety_distance : float
        Extra clearance between robot bodies, metres (default 0.1).
    braking_deceleration : float
        Deceleration used to place stop points one braking distance before a zone, m/s²
        (default 1.0).
    reaction_latency : float
        Time between deciding to stop and starting to brake, seconds (default 0.1).
    min_gap : float or None
        Time gap (s) a synchronised plan keeps between two robots' zone occupancies (from
        braking point to exit); None: 0 (theory §12).
    """

    safety_distance: float = 0.1
    braking_deceleration: float = 1.0
    reaction_latency: float = 0.1
    min_gap: float | None = None


@dataclass(frozen=True, eq=False)
class Robot:
    """One robot: its closed path, footprint, consumption and speed limits.

    Parameters
    ----------
    name : str
        Unique within the scenario.
    path : ClosedPath
        The closed path, arc length ``s`` in ``[0, L)``.
    footprint_radius : float
        Radius ``ρ`` of the closed disk footprint, metres.
    consumption : array_like, shape (N,)
        Consumption rate ``c(q) >= 0`` at each point while covered, field units per second.
    speed : SpeedLimits
        Position-dependent speed limits along ``path``.
    basis : BasisSpec
        Controller basis.
    start : float
        Arc length of the start position, metres, in ``[0, L)``.
    body_radius : float
        Radius of the robot's body for collision avoidance, metres.
    laps_per_period : int or None
        Laps per common period of a synchronised plan (theory §12); None: chosen by the solver.
    model : UnicycleModel or QuadrotorModel
        The platform (``robots[].model``; default a unicycle).
    """

    name: str
    path: ClosedPath
    footprint_radius: float
    consumption: FloatArray
    speed: SpeedLimits
    basis: BasisSpec = field(default_factory=BasisSpec)
    start: float = 0.0
    body_radius: float = 0.2
    laps_per_period: int | None = None
    model: UnicycleModel | QuadrotorModel = field(default_factory=UnicycleModel)

    def __post_init__(self) -> None:
        c = frozen(self.consumption)
        if c.ndim != 1 or not np.all(np.isfinite(c) & (c >= 0)):
            msg = f"robot {self.name!r}: consumption must be finite rates >= 0 (got {c.tolist()})"
            raise ScenarioError(msg)
        object.__setattr__(self, "consumption", c)
        object.__setattr__(self, "footprint_radius", float(self.footprint_radius))
        object.__setattr__(self, "start", float(self.start))
        object.__setattr__(self, "body_radius", float(self.body_radius))

    @property
    def length(self) -> float:
        """Path length ``L`` in metres."""
        return float(self.path.length)


@dataclass(frozen=True, eq=False)
class FieldModel:
    """The field the points carry (theory §1 linear, §9 Kalman variance).

    Parameters
    ----------
    model : {"linear", "kalman"}
        ``linear``: production and consumption (dust). ``kalman``: the variance of a random
        walk at each point, ``dP/dt = W − Σ_r P² / V_r`` while covered.
    process_noise : ndarray (N,), optional
        ``W`` (variance / s, >= 0), kalman only.
    measurement_noise : ndarray (N,), optional
        ``V`` (variance · s, > 0), the same for every robot, kalman only.
    """

    model: str = "linear"
    process_noise: FloatArray | None = None
    measurement_noise: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.model not in ("linear", "kalman"):
            msg = f"field.model must be 'linear' or 'kalman' (got {self.model!r})"
            raise ScenarioError(msg)
        if self.model == "kalman":
            for name in ("process_noise", "measurement_noise"):
                if getattr(self, name) is None:
                    msg = (
                        f"field.{name} is required with field.model: kalman (a number or one "
                        "value per point)"
                    )
                    raise ScenarioError(msg)
        for name in ("process_noise", "measurement_noise"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, frozen(np.asarray(v, dtype=np.float64)))

    @property
    def is_kalman(self) -> bool:
        """True for the Kalman variance field."""
        return self.model == "kalman"


@dataclass(frozen=True, eq=False)
class Scenario:
    """A complete, validated scenario: points, robots, avoidance settings.

    Build one with :func:`load_scenario` or :func:`scenario_from_dict`. Robot ``r``'s
    consumption has one entry per point. ``coverage()`` computes the exact coverage arcs
    ``F_r(q)`` once and caches them.

    Parameters
    ----------
    points : Points
    robots : tuple of Robot
    avoidance : AvoidanceSettings
    source : str or None
        The file the scenario came from (for messages and reports), if any.
    field_model : FieldModel
        The linear field (default) or the Kalman variance field (theory §9).
    """

    points: Points
    robots: tuple[Robot, ...]
    avoidance: AvoidanceSettings = field(default_factory=AvoidanceSettings)
    source: str | None = None
    field_model: FieldModel = field(default_factory=FieldModel)
    _coverage: tuple[CoverageArcs, ...] | None = field(
        default=None, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        robots = tuple(self.robots)
        if not robots:
            msg = "robots: a scenario needs at least one robot (got none)"
            raise ScenarioError(msg)
        names = [r.name for r in robots]
        for i, name in enumerate(names):
            if name in names[:i]:
                msg = (
                    f"robots[{i}].name: duplicate robot name {name!r} (also "
                    f"robots[{names.index(name)}].name); give every robot a unique name"
                )
                raise ScenarioError(msg)
        n = len(self.points)
        for i, r in enumerate(robots):
            if r.consumption.shape != (n,):
                msg = (
                    f"robots[{i}].consumption: expected one value per point, {n} "
                    f"(got {r.consumption.size})"
                )
                raise ScenarioError(msg)
        object.__setattr__(self, "robots", robots)
        fm = self.field_model
        for name in ("process_noise", "measurement_noise"):
            v = getattr(fm, name)
            if v is not None and v.shape != (n,):
                msg = f"field.{name}: expected one value per point, {n} (got {v.size})"
                raise ScenarioError(msg)

    @property
    def n_points(self) -> int:
        """Number of points ``N``."""
        return len(self.points)

    @property
    def names(self) -> tuple[str, ...]:
        """Robot names in file order."""
        return tuple(r.name for r in self.robots)

    def robot(self, name: str) -> Robot:
        """The robot called ``name``; raises ``ScenarioError`` naming the known robots."""
        for r in self.robots:
            if r.name == name:
                return r
        msg = f"no robot named {name!r} (the scenario has {', '.join(self.names)})"
        raise ScenarioError(msg)

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Scenario map (paths, footprints, points coloured by production); returns the artists.

        Delegates to :func:`persimon.plotting.plot_scenario` (keyword arguments such as
        ``zones=`` are passed on); matplotlib is imported only when this is called.
        """
        from persimon.plotting import plot_scenario

        return plot_scenario(self, ax, **kwargs)

    def coverage(self) -> tuple[CoverageArcs, ...]:
        """Exact coverage arcs ``F_r(q)`` per robot (computed on first call, then cached)."""
        if self._coverage is None:
            from persimon.geometry import disk_coverage

            arcs = tuple(
                disk_coverage(r.path, r.footprint_radius, self.points.xy) for r in self.robots
            )
            # The scenario is frozen; the cache is derived data, so bypassing the freeze is
            # safe (it never changes what the scenario means).
            object.__setattr__(self, "_coverage", arcs)
        assert self._coverage is not None
        return self._coverage
