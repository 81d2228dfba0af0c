"""A Gymnasium environment for one robot (the others, if any, drive fixed speeds)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.env._parallel import PersistentMonitoringEnv, RewardFn
from persimon.errors import InputError

__all__ = ["SingleRobotEnv"]

FloatArray = NDArray[np.float64]


class SingleRobotEnv(gymnasium.Env[Any, Any]):
    """One robot of a scenario as a Gymnasium ``Env``.

    Parameters
    ----------
    scenario : Scenario
    robot : str, optional
        The controlled robot (default the first).
    others : mapping name -> float, optional
        Constant action of every other robot, in the units of ``action``; default its top
        speed.
    action : {"unit", "speed"}
        Default ``unit`` (Gymnasium's checker asks for a normalised action space).
    decision_interval, horizon, reward, seed, avoid_collisions, decision_points, map_shape,
    initial_field, true_production, random_production
        As in :class:`PersistentMonitoringEnv`.

    Spaces, reward and exactness are those of :class:`PersistentMonitoringEnv`; ``step``
    returns the controlled robot's observation and the shared reward.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        scenario: Any,
        robot: str | None = None,
        *,
        others: Mapping[str, float] | None = None,
        decision_interval: float = 1.0,
        horizon: float = 100.0,
        reward: str | RewardFn = "max",
        seed: int | None = None,
        avoid_collisions: bool = True,
        decision_points: Mapping[str, ArrayLike] | None = None,
        map_shape: tuple[int, int] = (8, 8),
        action: str = "unit",
        initial_field: ArrayLike = 0.0,
        true_production: ArrayLike | None = None,
        random_production: float | None = None,
    ) -> None:
        super().__init__()
        self.multi = PersistentMonitoringEnv(
            scenario, decision_interval=decision_interval, horizon=horizon, reward=reward,
            seed=seed, avoid_collisions=avoid_collisions, decision_points=decision_points,
            map_shape=map_shape, action=action,
            initial_field=initial_field, true_production=true_production,
            random_production=random_production,
        )
        names = self.multi.possible_agents
        self.robot = names[0] if robot is None else str(robot)
        if self.robot not in names:
            msg = f"robot {self.robot!r} is not in the scenario (robots: {', '.join(names)})"
            raise InputError(msg)
        speeds = dict(others or {})
        self._others: dict[str, FloatArray] = {}
        for r, name in enumerate(names):
            if name != self.robot:
                top = 1.0 if action == "unit" else float(self.multi.world.limits[r].v_max.max())
                v = speeds.get(name, top)
                self._others[name] = np.array([float(v)])
        self.observation_space = self.multi.observation_space(self.robot)
        self.action_space = self.multi.action_space(self.robot)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, FloatArray], dict[str, Any]]:
        """Back to t = 0; ``seed`` seeds the random production deposits."""
        super().reset(seed=seed)
        obs, infos = self.multi.reset(seed=seed, options=options)
        return obs[self.robot], infos[self.robot]

    def step(self, action: Any) -> tuple[dict[str, FloatArray], float, bool, bool,
                                         dict[str, Any]]:
        """Drive the robot at ``action`` m/s for one decision interval."""
        acts: dict[str, Any] = {self.robot: action, **self._others}
        obs, rew, term, trunc, infos = self.multi.step(acts)
        return (obs[self.robot], rew[self.robot], term[self.robot], trunc[self.robot],
                infos[self.robot])

    @property
    def peak_field(self) -> float:
        """Largest field over all points since reset."""
        return self.multi.peak_field
