"""The frozen simulation result."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon._arrays import frozen_or_none
from persimon.motion import Trajectory

__all__ = ["SimulationResult"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Outcome of a field simulation over ``[t_start, t_start + duration]``.

    Attributes
    ----------
    duration : float
        Simulated time in seconds.
    peak_field : float
        Maximum of the field over all points and all times (field units).
    final_field : ndarray, shape (N,)
        Field at the end of the run.
    peak_per_point : ndarray, shape (N,)
        Maximum over time of the field at each point (including the initial field).
    times : ndarray, shape (S,)
        Sample times in seconds (exact field values there, not interpolated).
    max_field : ndarray, shape (S,)
        Maximum over points of the field at each sample time.
    robot_names : tuple of str
        Robot names, in scenario order.
    trajectories : tuple of Trajectory
        The trajectory each robot followed, same order.
    t_start : float
        Start time in seconds.
    peak_time : ndarray, shape (N,)
        A time (s) at which each point reached its peak.
    n_coverage_events : int
        Footprint entries and exits processed (point-events).
    n_deposits : int
        Random production deposits (0 for deterministic production).
    method : str
        ``"exact"`` (event-driven) or ``"fixed-step"``.
    dt : float or None
        Step of the fixed-step simulator in seconds.
    snapshot_times : ndarray, shape (n,), optional
        Times of the full-field snapshots.
    snapshots : ndarray, shape (n, N), optional
        The field at every point at ``snapshot_times``.
    metadata : dict
        Free-form provenance (seed, production model, ...), JSON-ready.
    """

    duration: float
    peak_field: float
    final_field: FloatArray
    peak_per_point: FloatArray
    times: FloatArray
    max_field: FloatArray
    robot_names: tuple[str, ...]
    trajectories: tuple[Trajectory, ...]
    t_start: float = 0.0
    peak_time: FloatArray | None = None
    n_coverage_events: int = 0
    n_deposits: int = 0
    method: str = "exact"
    dt: float | None = None
    snapshot_times: FloatArray | None = None
    snapshots: FloatArray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in (
            "final_field",
            "peak_per_point",
            "times",
            "max_field",
            "peak_time",
            "snapshot_times",
            "snapshots",
        ):
            object.__setattr__(self, name, frozen_or_none(getattr(self, name)))
        object.__setattr__(self, "duration", float(self.duration))
        object.__setattr__(self, "peak_field", float(self.peak_field))
        object.__setattr__(self, "t_start", float(self.t_start))
        object.__setattr__(self, "robot_names", tuple(str(n) for n in self.robot_names))
        object.__setattr__(self, "trajectories", tuple(self.trajectories))
        object.__setattr__(self, "metadata", dict(self.metadata))

    @property
    def n_points(self) -> int:
        """Number of points ``N``."""
        return int(self.final_field.size)

    @property
    def t_end(self) -> float:
        """End time in seconds."""
        return self.t_start + self.duration

    @property
    def n_events(self) -> int:
        """All point-events: footprint entries/exits plus deposits."""
        return self.n_coverage_events + self.n_deposits

    def trajectory(self, name: str) -> Trajectory:
        """The trajectory of the robot called ``name``."""
        return self.trajectories[self.robot_names.index(name)]

    def plot(self, ax: Any = None, *, compare: Any = None) -> Any:
        """Maximum field over time (against ``compare``, e.g. constant speed); returns artists.

        Delegates to :func:`persimon.plotting.plot_max_field`: ``artists.lines[0]`` holds
        exactly ``(times, max_field)``. matplotlib is imported only when this is called and
        ``plt.show()`` is never called.
        """
        from persimon.plotting import plot_max_field

        return plot_max_field(self, compare, ax)
