"""Optimal speed controllers: bases, the LPs of theory §4, verification, solution files.

>>> from types import SimpleNamespace
>>> arcs = SimpleNamespace(length=4.0, n_points=1, indptr=[0, 1], start=[0.0], end=[1.0])
>>> robot = RobotProblem.constant_limits("a", arcs, [2.0], 0.5, 1.0, count=4)
>>> sol = solve(ControlProblem([0.5], (robot,)))
>>> sol.status.value, round(sol.stability_margin, 6)   # 2 * (1/0.5) / (2 + 3) - 0.5
('optimal', 0.3)
"""

from typing import TYPE_CHECKING as _TYPE_CHECKING

from persimon._lazy import lazy_exports as _lazy_exports
from persimon.controllers._basis import Basis, build_basis
from persimon.controllers._highs import Status
from persimon.controllers._problem import ControlProblem, RobotProblem
from persimon.controllers._solution import (
    ConstantSpeedComparison,
    RobotSolution,
    Solution,
    load_solution,
    with_solution_starts,
    write_solution,
    write_speed_csv,
    write_trajectory_csv,
)
from persimon.controllers._solve import solve
from persimon.controllers._verify import (
    counted_points,
    point_slack,
    stability_margin,
    steady_state_peak,
)

if _TYPE_CHECKING:
    from persimon.controllers._kalman import solve_kalman

__all__ = [
    "Basis",
    "ConstantSpeedComparison",
    "ControlProblem",
    "RobotProblem",
    "RobotSolution",
    "Solution",
    "Status",
    "build_basis",
    "counted_points",
    "load_solution",
    "point_slack",
    "solve",
    "solve_kalman",
    "stability_margin",
    "steady_state_peak",
    "with_solution_starts",
    "write_solution",
    "write_speed_csv",
    "write_trajectory_csv",
]


# The variance objective's solver on first use (a margin solve does not load it).
__getattr__ = _lazy_exports(__name__, {"solve_kalman": "persimon.controllers._kalman"})
