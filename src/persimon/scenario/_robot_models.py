"""Robot models: the platform a robot is (``robots[].model`` in the scenario file).

Each model is a frozen value with the same few members, looked up by ``kind``:

``acceleration_bound``
    Largest horizontal acceleration (m/s²) the platform can produce, or ``None`` (given by
    the scenario's limits instead). Planning and stop-and-go use it as ``max_accel`` /
    ``max_decel`` when the scenario gives none.
``altitude``, ``half_height``
    Centre height (m) and vertical half-height (m) of the robot's exclusion ellipsoid: two
    robots whose vertical extents ``[altitude ± half_height]`` do not overlap never conflict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from persimon.errors import ScenarioError

__all__ = ["GRAVITY", "ROBOT_MODELS", "QuadrotorModel", "RobotModel", "UnicycleModel"]

#: Standard gravity (m/s²).
GRAVITY = 9.80665


@dataclass(frozen=True)
class UnicycleModel:
    """A ground robot: unicycle kinematics tracked by dynamic feedback linearisation.

    Its exclusion volume is a sphere of the body radius on the ground.
    """

    kind: Literal["unicycle"] = "unicycle"

    @property
    def altitude(self) -> float:
        """On the ground: 0 m."""
        return 0.0

    @property
    def acceleration_bound(self) -> float | None:
        """None: the scenario's limits apply."""
        return None

    def half_height(self, body_radius: float) -> float:
        """Vertical half-height (m) of the exclusion volume: the body radius."""
        return float(body_radius)


@dataclass(frozen=True)
class QuadrotorModel:
    """A quadrotor at constant altitude: a point mass with thrust and tilt limits.

    Horizontal flight at constant height needs a vertical thrust ``m g`` and gives a
    horizontal acceleration ``g tan φ`` at tilt ``φ``; the thrust ``m g / cos φ`` must stay
    below ``max_thrust_ratio · m g``, so ``cos φ >= 1 / max_thrust_ratio``. The bound is
    ``g · tan(min(max_tilt, arccos(1 / max_thrust_ratio)))``.

    Attributes
    ----------
    altitude : float
        Flight height (m, >= 0).
    max_tilt_deg : float
        Largest tilt (degrees, in (0, 60]).
    max_thrust_ratio : float
        Largest thrust over hover thrust (> 1).
    downwash : float
        Vertical half-height (m, > 0) of the exclusion ellipsoid (the downwash below it).
    """

    altitude: float
    max_tilt_deg: float = 20.0
    max_thrust_ratio: float = 2.0
    downwash: float = 0.5
    kind: Literal["quadrotor"] = "quadrotor"

    def __post_init__(self) -> None:
        checks = (("altitude", self.altitude >= 0, ">= 0 m"),
                  ("max_tilt_deg", 0 < self.max_tilt_deg <= 60, "in (0, 60] degrees"),
                  ("max_thrust_ratio", self.max_thrust_ratio > 1, "> 1"),
                  ("downwash", self.downwash > 0, "> 0 m"))
        for name, ok, want in checks:
            value = float(getattr(self, name))
            if not (math.isfinite(value) and ok):
                msg = f"model.{name} of a quadrotor must be {want} (got {value})"
                raise ScenarioError(msg)

    @property
    def tilt_limit(self) -> float:
        """Usable tilt (rad): the smaller of the tilt and the thrust limit."""
        return min(math.radians(self.max_tilt_deg), math.acos(1.0 / self.max_thrust_ratio))

    @property
    def acceleration_bound(self) -> float:
        """``g tan φ_max`` (m/s²)."""
        return GRAVITY * math.tan(self.tilt_limit)

    def half_height(self, body_radius: float) -> float:
        """Vertical half-height (m) of the exclusion ellipsoid: the downwash."""
        return float(self.downwash)


RobotModel = UnicycleModel | QuadrotorModel

#: The robot models by ``kind``.
ROBOT_MODELS: dict[str, type[UnicycleModel] | type[QuadrotorModel]] = {
    "unicycle": UnicycleModel, "quadrotor": QuadrotorModel}
