"""Synchronised plans under acceleration limits: a cell plan made drivable (theory §12).

The LPs of §12 need event times linear in the slowness, which ramps break. So the cell plan
is planned as usual and then *made drivable*: every robot drives its cells with the ramps of
:class:`~persimon.motion.DrivableProfile` (the fastest motion below the cells within the
limits), each robot's cells are slowed by one common factor until its drivable lap is exactly
``T'/m_r`` for one common period ``T'`` (the longest drivable ``m_r`` laps), and each phase is
set so that the robot passes its zones when the cell plan did (a circular mean of the time
shifts). The result is *not* the LP's optimum any more; it is checked from scratch: the peak by
exact simulation of the motions over one period from the periodic state, the zones by the
braking stop-and-go supervisor (zero stops or it is refused).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from persimon.controllers._accel import cell_limits
from persimon.controllers._problem import ControlProblem
from persimon.controllers._sync_lp import Layout, Plan, ZoneSpec
from persimon.controllers._sync_programs import certify_motions
from persimon.motion import DrivableProfile

__all__ = ["DrivablePlan", "make_drivable"]

FloatArray = NDArray[np.float64]

#: Relative agreement of the drivable lap times with ``T'/m_r`` (bisection stops there).
PERIOD_RTOL = 1e-13


@dataclass(frozen=True, eq=False)
class DrivablePlan:
    """Drivable motions of a synchronised plan, their start arc lengths and common period."""

    plan: Plan  # slowness actually rendered, phases of the motions, T'
    motions: tuple[DrivableProfile, ...]
    starts: FloatArray
    peak: float
    drift: float  # largest |zone time shift| left after the phase alignment (s)


def _motion(problem: ControlProblem, layout: Layout, r: int, alpha: FloatArray
            ) -> DrivableProfile:
    prof = layout.bases[r].render(alpha)
    acc, dec = cell_limits(problem.robots[r], prof.breakpoints)
    return DrivableProfile(prof, acc, dec)


def _slowed(problem: ControlProblem, layout: Layout, r: int, alpha: FloatArray,
            target: float) -> tuple[FloatArray, DrivableProfile] | None:
    """``clip(k α)`` with the smallest ``k >= 1`` whose drivable lap lasts ``target`` s."""
    b = layout.bases[r]

    def at(k: float) -> tuple[FloatArray, DrivableProfile]:
        a = np.clip(alpha * k, b.lower, b.upper)
        return a, _motion(problem, layout, r, a)

    a, m = at(1.0)
    if m.period >= target * (1 - PERIOD_RTOL):
        return a, m
    hi = 2.0
    while at(hi)[1].period < target:
        if np.all(np.clip(alpha * hi, b.lower, b.upper) >= b.upper):
            return None  # even at v_min everywhere the lap is shorter
        hi *= 2.0
    lo = 1.0
    for _ in range(200):  # bisection: the drivable lap time grows with k
        mid = 0.5 * (lo + hi)
        if at(mid)[1].period < target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= PERIOD_RTOL * hi:
            break
    return at(hi)


def make_drivable(problem: ControlProblem, layout: Layout, plan: Plan,
                  specs: Sequence[ZoneSpec]) -> DrivablePlan | None:
    """The cell plan ``plan`` driven with ramps on one common period (module docstring).

    None if some robot cannot stretch its drivable lap to the common period (v_min).
    """
    n = len(layout.bases)
    first = [_motion(problem, layout, r, plan.alphas[r]) for r in range(n)]
    T2 = max(m * mo.period for m, mo in zip(layout.laps, first, strict=True))
    alphas, motions = [], []
    for r in range(n):
        got = _slowed(problem, layout, r, plan.alphas[r], T2 / layout.laps[r])
        if got is None:
            return None
        alphas.append(got[0])
        motions.append(got[1])
    thetas = np.zeros(n)
    drift = 0.0
    for r, mo in enumerate(motions):
        lap = T2 / layout.laps[r]
        b = layout.bases[r]
        refs = [s0 for z in specs for k, s0 in zip(z.robots, z.start, strict=True) if k == r]
        refs = refs or [0.0]
        # When the cell plan passes each reference point (its time axis stretched to T2),
        # minus when the drivable motion from s = 0 does: the phase that keeps them together.
        shift = np.array([
            (float(plan.thetas[r]) + float((b.integrate([0.0], [s]) @ plan.alphas[r])[0]))
            * T2 / plan.period - float(mo.time_to(s))
            for s in refs
        ])
        ang = 2 * math.pi * shift / lap
        th = lap * math.atan2(float(np.mean(np.sin(ang))), float(np.mean(np.cos(ang)))) / (
            2 * math.pi)
        thetas[r] = th
        dev = (shift - th + 0.5 * lap) % lap - 0.5 * lap
        drift = max(drift, float(np.max(np.abs(dev))))
    starts = np.array([
        float(mo.position_after(float((-th) % mo.period), 0.0)) % mo.profile.length
        for mo, th in zip(motions, thetas, strict=True)
    ])
    peak = certify_motions(problem, motions, starts, T2)
    return DrivablePlan(Plan(tuple(alphas), thetas - thetas[0], T2), tuple(motions), starts,
                        peak, drift)
