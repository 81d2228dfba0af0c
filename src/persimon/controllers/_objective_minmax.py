"""The ``minmax`` objective: minimise the steady-state peak field of ONE robot (theory §4.2).

Implements the :class:`~persimon.controllers._objective.Objective` interface; the LP itself is
in ``_minmax``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from persimon.controllers._basis import Basis
from persimon.controllers._diagnose import best_alone, name_points
from persimon.controllers._highs import SolverTolerances, Status
from persimon.controllers._minmax import solve_minmax_lp
from persimon.controllers._objective import Optimum, Options, Verdict
from persimon.controllers._problem import ControlProblem
from persimon.controllers._tolerance import (
    minmax_margin_allowance,
    peak_allowance,
    rounding_floor,
)
from persimon.controllers._verify import counted_points, steady_state_peak
from persimon.errors import InputError
from persimon.motion import SpeedProfile

__all__ = ["check", "optimise", "verify"]

FloatArray = NDArray[np.float64]


def check(problem: ControlProblem, options: Options) -> None:
    """One robot, no waiting (a waiting robot's field is not periodic)."""
    if np.any(np.asarray(problem.waiting) > 0):
        msg = (
            "waiting_per_lap applies to the margin objective only (a waiting robot's field is "
            "not periodic); use --objective margin"
        )
        raise InputError(msg)
    n = len(problem.robots)
    if n != 1:
        msg = (
            f"--objective minmax handles exactly one robot (got {n}): with several robots "
            f"the field is not periodic and has no exact peak LP; use --objective margin"
        )
        raise InputError(msg)


def optimise(
    problem: ControlProblem,
    bases: list[Basis],
    phis: list[sps.csr_array],
    counted: NDArray[np.bool_],
    options: Options,
) -> Optimum:
    """Solve the window-row LP; an infeasible ``--min-margin`` names the points that miss it."""
    r = problem.robots[0]
    res = solve_minmax_lp(
        r,
        bases[0],
        phis[0],
        problem.production,
        counted,
        options.min_margin,
        row_generation=options.row_generation,
    )
    stats = {
        "rows_used": res.rows,
        "rows_distinct": res.rows_total,
        "rounds": res.rounds,
        "iterations": res.iterations,
        "lp_seconds": res.seconds,
    }
    text = res.message
    infeasible = np.zeros(0, dtype=np.intp)
    if res.status is Status.INFEASIBLE:
        best, _ = best_alone(problem)
        short = best.sum(axis=0) - problem.production
        bad = np.flatnonzero(counted & (short < options.min_margin))
        bad = bad[np.argsort(short[bad])]
        where = (
            f"; even alone, {name_points(problem, bad)} cannot reach it (best "
            f"{float(short[bad[0]]):.6g} at {problem.point_label(int(bad[0]))})"
            if bad.size
            else " for all points at once"
        )
        text = (
            f"no controller within the speed limits keeps the stability margin >= "
            f"{options.min_margin:g} field units/s (--min-margin){where}; lower --min-margin "
            f"or use --objective margin to see the largest margin possible"
        )
        infeasible = bad
    return Optimum(
        res.status,
        text,
        res.coefficients,
        res.peak,
        stats,
        infeasible,
        tolerances=res.tolerances,
        row_tolerance=res.row_tolerance,
    )


def verify(
    problem: ControlProblem,
    profiles: list[SpeedProfile],
    bases: list[Basis],
    slack: FloatArray,
    optimum: Optimum,
    options: Options,
) -> Verdict:
    """The exact steady-state peak must be within HiGHS's tolerances of the LP's ``Z̄``.

    With later stages ``Z̄`` may have moved up by up to ``optimum.gap`` from the first-stage
    optimum ``optimum.value``; the recomputed margin must reach ``δ``.
    """
    mask = counted_points(problem)
    margin = float(np.min(slack[mask]))
    r = problem.robots[0]
    per_point = steady_state_peak(r.arcs, r.consumption, problem.production, profiles[0])
    peak = float(np.max(per_point))
    lp_value = optimum.value
    tols = optimum.tolerances or SolverTolerances(0.0, 0.0, 0)
    above, below = peak_allowance(problem, tols, optimum.row_tolerance)
    above += optimum.gap
    floor = rounding_floor(problem, bases[0].size)
    mtol = minmax_margin_allowance(problem, tols, options.min_margin, optimum.row_tolerance)
    bad_peak = not np.isfinite(peak) or not (lp_value - below <= peak <= lp_value + above)
    if bad_peak or margin < options.min_margin - mtol - floor:
        msg = (
            f"verification failed: the exact steady-state peak of the returned speeds is "
            f"{peak:.9g} (LP {lp_value:.9g}; HiGHS's tolerances, primal {tols.primal:.3g} and "
            f"dual {tols.dual:.3g}, allow [{lp_value - below:.9g}, {lp_value + above:.9g}]) "
            f"and the recomputed margin is {margin:.9g} (required {options.min_margin:.9g} "
            f"less {mtol:.3g})"
        )
        return Verdict(Status.ERROR, msg, peak, np.zeros(0, dtype=np.intp))
    binding = np.flatnonzero(mask & (slack <= margin + mtol + floor))
    return Verdict(Status.OPTIMAL, "verified", peak, binding)
