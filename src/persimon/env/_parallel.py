"""The PettingZoo environment: one agent per robot, the exact field underneath."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray
from pettingzoo import ParallelEnv

from persimon.env._observe import PAD, FieldMap, Footprint
from persimon.env._state import World
from persimon.errors import InputError
from persimon.motion import Trajectory

__all__ = ["REWARDS", "PersistentMonitoringEnv", "RewardFn"]

FloatArray = NDArray[np.float64]
#: ``reward(field_end, peak_per_point, dt) -> float``: the field (N,) at the end of the
#: step, each point's maximum (N,) over the step, and the step's length in seconds.
RewardFn = Callable[[FloatArray, FloatArray, float], float]


def _max_reward(z: FloatArray, peak: FloatArray, dt: float) -> float:
    return -float(peak.max(initial=0.0))


def _mean_reward(z: FloatArray, peak: FloatArray, dt: float) -> float:
    return -float(z.mean())


#: Rewards by name: ``"max"`` is minus the largest field over all points and over the whole
#: step (exact, not sampled); ``"mean"`` minus the mean field over points at the step's end.
REWARDS: dict[str, RewardFn] = {"max": _max_reward, "mean": _mean_reward}


class PersistentMonitoringEnv(ParallelEnv):  # type: ignore[misc]
    """Persistent monitoring as a PettingZoo ``ParallelEnv``: every robot picks its speed.

    Parameters
    ----------
    scenario : Scenario
        Points, production, robots, paths, footprints and speed limits.
    decision_interval : float
        Seconds between decisions (> 0). A step ends earlier when a robot reaches one of its
        ``decision_points`` and always ends at ``horizon``.
    horizon : float
        Episode length in seconds (> 0); the episode is truncated there.
    reward : {"max", "mean"} or callable
        Shared by all agents (``"max"``, ``"mean"`` or a :data:`RewardFn`).
    seed : int, optional
        Default seed of the random production deposits (``reset(seed=...)`` overrides it).
    avoid_collisions : bool
        Run the stop-and-go supervisor online (default): a robot reaching the stop point of a
        busy collision zone stops there, whatever its action, until the zone is released
        (first come, first served; zones of :func:`persimon.avoidance.find_zones`). False:
        robots drive through each other, as ``simulate`` without ``--avoid-collisions``.
    decision_points : mapping robot name -> array_like, optional
        In-lap arc lengths (m) where that robot's step ends (e.g. the cell boundaries of a
        speed profile, see :func:`lp_policy`).
    map_shape : (int, int)
        Rows and columns of the coarse field map.
    action : {"speed", "unit"}
        ``speed``: the action is the speed in m/s; ``unit``: a fraction ``a`` in [0, 1] of the
        speed range of the piece the robot is on, ``v = v_min(s) + a (v_max(s) - v_min(s))``
        (the normalised space RL libraries prefer).
    initial_field, true_production, random_production
        As in :func:`persimon.sim.simulate`.

    Notes
    -----
    Agents are the robot names. Action (``action="speed"``): ``Box(v_lo, v_hi, (1,),
    float64)``, the speed in m/s for the step, with ``v_lo``/``v_hi`` the robot's smallest
    ``v_min``/largest ``v_max`` on the path; the env clips it to the limits of the piece the
    robot is on, again at every speed-limit breakpoint it crosses (``action="unit"``:
    ``Box(0, 1, (1,))``, mapped onto each piece's range). Observation (``Dict``, all float64):

    ``position`` (1,)
        In-lap arc length in ``[0, L)``, m.
    ``speed`` (1,)
        Speed driven on the last stretch, m/s (0 after reset).
    ``time`` (1,)
        Seconds since reset.
    ``footprint`` (F,)
        Field at the points under the footprint, in point order, padded with -1 to the
        largest number ``F`` of points the footprint ever covers at once.
    ``map`` (rows, cols)
        Largest field among the points of each cell of a grid over the points' bounding box.

    Between decisions every robot drives at a constant speed (per speed-limit piece), so the
    field is integrated exactly, event to event: a fixed-speed policy reproduces
    :func:`persimon.sim.simulate` of the same constant-speed profiles.
    """

    metadata: dict[str, Any] = {"name": "persimon_monitoring_v0", "render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        scenario: Any,
        *,
        decision_interval: float = 1.0,
        horizon: float = 100.0,
        reward: str | RewardFn = "max",
        seed: int | None = None,
        avoid_collisions: bool = True,
        decision_points: Mapping[str, ArrayLike] | None = None,
        map_shape: tuple[int, int] = (8, 8),
        action: str = "speed",
        initial_field: ArrayLike = 0.0,
        true_production: ArrayLike | None = None,
        random_production: float | None = None,
    ) -> None:
        dt = float(decision_interval)
        H = float(horizon)
        if not (np.isfinite(dt) and dt > 0):
            msg = f"decision_interval must be a time > 0 s (got {decision_interval})"
            raise InputError(msg)
        if not (np.isfinite(H) and H > 0):
            msg = f"horizon must be a time > 0 s (got {horizon})"
            raise InputError(msg)
        if action not in ("speed", "unit"):
            msg = f"action must be 'speed' or 'unit' (got {action!r})"
            raise InputError(msg)
        self._unit = action == "unit"
        if isinstance(reward, str):
            if reward not in REWARDS:
                msg = f"reward must be one of {sorted(REWARDS)} or a callable (got {reward!r})"
                raise InputError(msg)
            self._reward = REWARDS[reward]
        elif callable(reward):
            self._reward = reward
        else:
            msg = f"reward must be one of {sorted(REWARDS)} or a callable (got {reward!r})"
            raise InputError(msg)
        if len(map_shape) != 2 or min(int(map_shape[0]), int(map_shape[1])) < 1:
            msg = f"map_shape must be two integers >= 1 (got {map_shape})"
            raise InputError(msg)
        self.scenario = scenario
        self.decision_interval = dt
        self.horizon = H
        self._seed = seed
        zones = None
        if avoid_collisions:
            from persimon.avoidance import find_zones

            zones = find_zones(scenario)
        self.world = World(scenario, decision_points=decision_points,
                           initial_field=initial_field, true_production=true_production,
                           random_production=random_production, zones=zones)
        self.possible_agents: list[str] = list(self.world.names)
        self.agents: list[str] = []
        self._index = {a: r for r, a in enumerate(self.possible_agents)}
        self._foot = [Footprint(a) for a in self.world.arcs]
        self._map = FieldMap(np.asarray(scenario.points.xy), (int(map_shape[0]),
                                                              int(map_shape[1])))
        # The field grows at most at the production rate, so z0 + p_max H bounds it; random
        # deposits have no bound (the largest float stands in for one).
        w = self.world
        z_hi = (float(np.finfo(np.float64).max) if random_production is not None
                else float(w.z0.max(initial=0.0) + w.p_true.max(initial=0.0) * H))
        self._action_spaces: dict[str, spaces.Box] = {}
        self._observation_spaces: dict[str, spaces.Dict] = {}
        for r, a in enumerate(self.possible_agents):
            lim = self.world.limits[r]
            lo, hi = float(lim.v_min.min()), float(lim.v_max.max())
            L = float(self.world.lengths[r])
            self._action_spaces[a] = (spaces.Box(0.0, 1.0, (1,), np.float64) if self._unit
                                      else spaces.Box(lo, hi, (1,), np.float64))
            self._observation_spaces[a] = spaces.Dict({
                "position": spaces.Box(0.0, L, (1,), np.float64),
                "speed": spaces.Box(0.0, hi, (1,), np.float64),
                "time": spaces.Box(0.0, H, (1,), np.float64),
                "footprint": spaces.Box(PAD, z_hi, (self._foot[r].size,), np.float64),
                "map": spaces.Box(0.0, z_hi, self._map.shape, np.float64),
            })

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent: str) -> spaces.Dict:
        """The observation space of ``agent`` (see the class notes)."""
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """The action space of ``agent``: its speed in m/s."""
        return self._action_spaces[agent]

    # ------------------------------------------------------------------ views
    @property
    def time(self) -> float:
        """Seconds since reset."""
        return self.world.t

    @property
    def field(self) -> FloatArray:
        """The field now, shape (N,) (a copy)."""
        return self.world.z.copy()

    @property
    def peak_field(self) -> float:
        """Largest field over all points since reset (exact, the initial field included)."""
        return self.world.peak_field

    def trajectories(self) -> tuple[Trajectory, ...]:
        """The motion driven since reset, one exact Trajectory per robot (after a step)."""
        return self.world.trajectories()

    def _observe(self, r: int) -> dict[str, FloatArray]:
        w = self.world
        z = w.z
        return {
            "position": np.array([w.pos[r]]),
            "speed": np.array([w.speed[r]]),
            "time": np.array([min(w.t, self.horizon)]),
            "footprint": self._foot[r].values(z, float(w.pos[r])),
            "map": self._map.values(z),
        }

    def _infos(self) -> dict[str, dict[str, Any]]:
        w = self.world
        sup = w.supervisor
        return {a: {"unwrapped_position": w.unwrapped(r), "limits": w.limits_at(r),
                    "lap": int(w.lap[r]),
                    "waiting_for": None if sup is None else sup.waiting[r],
                    "wait_time": 0.0 if sup is None else sup.wait_time[r]}
                for a, r in self._index.items() if a in self.agents}

    # ------------------------------------------------------------------ API
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, dict[str, FloatArray]], dict[str, dict[str, Any]]]:
        """Robots back at their starts at t = 0 with the initial field."""
        if seed is not None:
            self._seed = int(seed)
        self.world.reset(self._seed)
        self.agents = list(self.possible_agents)
        obs = {a: self._observe(r) for a, r in self._index.items()}
        return obs, self._infos()

    def step(self, actions: Mapping[str, Any]) -> tuple[
        dict[str, dict[str, FloatArray]], dict[str, float], dict[str, bool],
        dict[str, bool], dict[str, dict[str, Any]],
    ]:
        """Drive every robot at its chosen speed for one decision interval."""
        if not self.agents:
            msg = "step() after the episode ended; call reset() first"
            raise InputError(msg)
        missing = [a for a in self.agents if a not in actions]
        if missing:
            msg = f"step() needs an action for every agent; none for {missing[0]!r}"
            raise InputError(msg)
        speeds = [float(np.asarray(actions[a], dtype=np.float64).ravel()[0])
                  for a in self.possible_agents]
        t_end = min(self.world.t + self.decision_interval, self.horizon)
        iv = self.world.advance(speeds, t_end, unit=self._unit)
        r_value = float(self._reward(self.world.z, iv.peak, iv.t_end - iv.t_start))
        done = iv.t_end >= self.horizon
        obs = {a: self._observe(r) for a, r in self._index.items()}
        rewards = dict.fromkeys(self.agents, r_value)
        terms = dict.fromkeys(self.agents, False)
        truncs = dict.fromkeys(self.agents, done)
        infos = self._infos()
        if done:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def render(self) -> None:
        """No rendering (use ``persimon animate`` on the driven trajectories)."""
        return None

    def close(self) -> None:
        """Nothing to release."""
        return None

    def state(self) -> FloatArray:
        """The global state: the whole field, shape (N,)."""
        return self.world.z.copy()
