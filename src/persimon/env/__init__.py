"""Reinforcement-learning environments on the exact simulator (extra ``persimon[rl]``).

:class:`PersistentMonitoringEnv` is a PettingZoo ``ParallelEnv`` with one agent per robot,
:class:`SingleRobotEnv` a Gymnasium ``Env`` for one robot, :func:`lp_policy` the LP speed
controllers as a policy. Shapes, rewards and the exactness argument: ``docs/env.md``.
"""

try:
    import gymnasium as _gymnasium  # noqa: F401
    import pettingzoo as _pettingzoo  # noqa: F401
except ImportError as _e:  # pragma: no cover - only without the extra
    _msg = "persimon.env needs the rl extra: pip install 'persimon[rl]'"
    raise ImportError(_msg) from _e

from persimon.env._parallel import PersistentMonitoringEnv, RewardFn
from persimon.env._policies import LPPolicy, lp_policy
from persimon.env._single import SingleRobotEnv
from persimon.env._supervise import supervise_instant

__all__ = [
    "LPPolicy",
    "PersistentMonitoringEnv",
    "RewardFn",
    "SingleRobotEnv",
    "lp_policy",
    "supervise_instant",
]
