"""Policies that drive the environments: the LP controllers, as a function of position."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon.errors import InputError
from persimon.motion import SpeedProfile

__all__ = ["LPPolicy", "lp_policy"]

FloatArray = NDArray[np.float64]


class LPPolicy:
    """The speed controllers of a solution as a policy: speed = ``v_r(position)``.

    The LP speed changes at the profile's cell boundaries, so the environment must end a
    step there: build it with ``decision_points=policy.decision_points``. Then every step
    drives one cell (or part of one) at its exact speed, and the run is the trajectory
    ``simulate`` follows (the peak agrees to rounding).

    Call it with the observations of a :class:`PersistentMonitoringEnv` (a mapping agent ->
    observation; returns agent -> action) or with one observation of a
    :class:`SingleRobotEnv` together with ``robot=`` (returns one action).
    """

    def __init__(self, profiles: Mapping[str, SpeedProfile]) -> None:
        self.profiles = dict(profiles)

    @property
    def decision_points(self) -> dict[str, FloatArray]:
        """In-lap cell boundaries (m) of every robot's profile, its last (``= L``) dropped."""
        return {n: np.asarray(p.breakpoints[:-1], dtype=np.float64)
                for n, p in self.profiles.items()}

    def speed(self, robot: str, position: float) -> float:
        """The controller's speed (m/s) of ``robot`` at in-lap arc length ``position`` (m)."""
        if robot not in self.profiles:
            msg = f"no controller for robot {robot!r} (have {sorted(self.profiles)})"
            raise InputError(msg)
        return float(self.profiles[robot].speed_at(position))

    def __call__(self, observations: Mapping[str, Any], robot: str | None = None) -> Any:
        if robot is not None:
            return np.array([self.speed(robot, float(observations["position"][0]))])
        return {a: np.array([self.speed(a, float(o["position"][0]))])
                for a, o in observations.items()}


def lp_policy(solution: Any) -> LPPolicy:
    """The policy of a :class:`~persimon.controllers.Solution` (its speed profiles).

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> sol = NS(robots=[NS(name="r1", profile=SpeedProfile([0.0, 4.0, 10.0], [1.0, 2.0]))])
    >>> pol = lp_policy(sol)
    >>> pol.decision_points["r1"].tolist(), pol.speed("r1", 4.0)
    ([0.0, 4.0], 2.0)
    """
    robots = getattr(solution, "robots", None)
    if robots is None:
        msg = f"lp_policy needs a Solution with speed profiles (got {type(solution).__name__})"
        raise InputError(msg)
    return LPPolicy({str(rs.name): rs.profile for rs in robots})
