"""Phase drift of a synchronised plan: where each robot is against where the plan has it.

A synchronised solution (theory §12) gives every robot a phase: its arc length at scenario
time 0 (``start``), so that robots sharing a zone pass it at planned, disjoint times. The
agents share the start epoch, so at scenario time ``t`` robot ``r`` should be at the plan's
``s_r(t)``; every stop, slow-down or restart moves it behind. The drift of a sample
``(t, s)`` is ``s − s_r(t)`` reduced modulo the lap length to ``[−L/2, L/2)`` (a robot a
whole lap behind is in phase again), in metres; negative means behind the plan.

The plan is the solution's own motion (what the synchronised LP certified: its cell profile,
or its drivable motion where the solution carries acceleration limits), not the motion the
agent drives: where the two differ (a cell profile driven with ramps, whose lap takes longer
than ``T/m``), the drift shows it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["PhaseDrift", "phase_drift", "synchronised_plans"]


def phase_drift(s: Any, s_plan: Any, length: float) -> np.ndarray:
    """``s − s_plan`` (m) reduced to ``[−L/2, L/2)``, elementwise."""
    d = np.asarray(s, dtype=np.float64) - np.asarray(s_plan, dtype=np.float64)
    out: np.ndarray = d - length * np.floor(d / length + 0.5)
    return out


def synchronised_plans(scenario: Any, solution: Any, duration: float) -> dict[str, Any]:
    """Each robot's planned :class:`~persimon.motion.Trajectory` from scenario time 0, for a
    synchronised solution (``{}`` for an independent one: its phases mean nothing).

    ``scenario`` must already carry the solution's starts (``with_solution_starts``).
    """
    if getattr(solution, "schedule", "independent") != "synchronised":
        return {}
    from persimon.runtime._reference import planned_trajectory

    # A little past the end: the last pose samples of a run may be a step beyond it.
    horizon = float(duration) + 10.0
    out = {}
    for r, rs in zip(scenario.robots, solution.robots, strict=True):
        motion = getattr(rs, "motion", None)
        out[r.name] = planned_trajectory(rs.profile if motion is None else motion,
                                         float(r.start), horizon)
    return out


class PhaseDrift:
    """Running phase drift of every robot against its plan (monitor and replay).

    Parameters
    ----------
    plans : mapping of robot name to Trajectory
        The planned motion from scenario time 0 (:func:`synchronised_plans`).
    """

    def __init__(self, plans: Mapping[str, Any]) -> None:
        self.plans = dict(plans)
        self.max: dict[str, float] = dict.fromkeys(self.plans, 0.0)
        self.t_max: dict[str, float | None] = dict.fromkeys(self.plans)
        self.last: dict[str, float | None] = dict.fromkeys(self.plans)

    def update(self, name: str, t: Sequence[float], s: Sequence[float]) -> list[float]:
        """Drift (m) of the samples ``(t, s)`` of robot ``name`` (empty without a plan)."""
        plan = self.plans.get(name)
        if plan is None or not t:
            return []
        tt = np.asarray(t, dtype=np.float64)
        inside = (tt >= float(plan.t[0])) & (tt <= float(plan.t[-1]))
        d = np.full(tt.size, math.nan)
        d[inside] = phase_drift(np.asarray(s)[inside], plan.position(tt[inside]), plan.length)
        for ti, di in zip(tt[inside], d[inside], strict=True):
            if abs(di) > self.max[name]:
                self.max[name], self.t_max[name] = abs(float(di)), float(ti)
        if inside.any():
            self.last[name] = float(d[inside][-1])
        return [float(x) for x in d]

    def summary(self) -> dict[str, dict[str, float | None]]:
        """Per robot: largest ``|drift|`` (m), when, and the last drift (m)."""
        return {n: {"max": self.max[n], "t_max": self.t_max[n], "final": self.last[n]}
                for n in self.plans}
