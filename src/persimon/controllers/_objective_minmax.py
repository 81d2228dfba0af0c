"""The ``minmax`` objective: minimise the steady-state peak field of ONE robot (theory §4.2).

Implements the :class:`~persimon.controllers._objective.Objective` interface; the LP itself is
in ``_minmax``.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import as_scipy
from persimon.controllers._basis import Basis
from persimon.controllers._diagnose import best_alone, name_points
from persimon.controllers._highs import SolverTolerances, Status
from persimon.controllers._margin import margin_program
from persimon.controllers._minmax import minmax_program, window_rows
from persimon.controllers._objective import Optimum, Options, Verdict
from persimon.controllers._objective_margin import staged_optimum
from persimon.controllers._prefix import uses_prefix
from persimon.controllers._prefix_minmax import prefix_minmax_optimum
from persimon.controllers._problem import ControlProblem, RobotProblem
from persimon.controllers._stages import Session, StageOutcome, keep_first, refine, solve_stage
from persimon.controllers._tolerance import (
    minmax_margin_allowance,
    peak_allowance,
    rounding_floor,
)
from persimon.controllers._verify import counted_points, steady_state_peak
from persimon.errors import InputError
from persimon.motion import SpeedProfile

if TYPE_CHECKING:
    import scipy.sparse as sps

    from persimon._sparse import Csr
else:
    from persimon._lazy import scipy_sparse as sps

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
            f"--objective minmax with --schedule independent handles exactly one robot (got "
            f"{n}): independent periods make the field aperiodic, with no exact peak LP; use "
            f"--schedule synchronised or --objective margin"
        )
        raise InputError(msg)


def optimise(
    problem: ControlProblem,
    bases: list[Basis],
    phis: list[Csr],
    counted: NDArray[np.bool_],
    options: Options,
) -> Optimum:
    """Solve the window-row LP; then the margin at the optimal peak, ``options.then``, tie-break.

    Field-unit rows are divided by ``s = max(p, c)`` (HiGHS's tolerances are absolute). An
    infeasible ``--min-margin`` names the points that miss it.
    """
    if uses_prefix(bases, problem.n_points):  # prefix-time rows, O(arcs) each (_prefix_minmax)
        # The prefix LP has the first stage only: with --then on up to MAX_STAGE_CELLS cells
        # the dense window rows run instead (they carry the later stages, as on the margin
        # objective's full prefix program); above it the first stage's vertex is returned and
        # the stages record says why.
        from persimon.controllers import _prefix_stages

        if options.then is None or bases[0].size > _prefix_stages.MAX_STAGE_CELLS:
            opt = prefix_minmax_optimum(problem, bases, counted, options)
            if opt.status is not Status.INFEASIBLE:
                if options.then is not None:
                    _prefix_stages.record_skipped(opt, "minmax", options.then_name,
                                                  bases[0].size)
                return opt
        phis = [bases[0].phi(problem.robots[0].arcs)]  # dense rows: stages, or name the points
    phi = as_scipy(phis[0])
    r0 = problem.robots[0]
    basis = bases[0]
    scale = max(float(np.max(problem.production, initial=0.0)), float(np.max(r0.consumption)))
    scale = scale if scale > 0 else 1.0
    r = dataclasses.replace(r0, consumption=np.asarray(r0.consumption) / scale)
    p = problem.production / scale
    delta = options.min_margin / scale
    mp = minmax_program(r, basis, phi, p, counted, delta, row_generation=options.row_generation)
    session = Session(mp.program)
    first = session.solve("minmax", mp.program)
    outcomes = [first]
    gap = 0.0
    if first.status is Status.OPTIMAL and options.then is not None:
        kept, gap = keep_first(mp.program, first, options.optimality_gap)
        margin_stage = _margin_at_peak(r, basis, phi, p, counted, delta, first, options)
        outcomes.append(margin_stage)
        if margin_stage.status is Status.OPTIMAL:
            b2 = margin_stage.value
            floor = max(b2 - options.optimality_gap * abs(b2), delta)
            cphi = sps.csr_array(sps.diags_array(r.consumption[counted]) @ phi[counted])
            k = cphi.shape[0]
            extra = kept.n_col - basis.size - 1
            rows = sps.hstack(
                [cphi, sps.csr_array(-(p[counted] + floor)[:, None]), sps.csr_array((k, extra))],
                format="csr",
            )
            kept = kept.with_rows(sps.csr_array(rows), np.zeros(k), np.full(k, np.inf))
            outcomes += refine(
                session, kept, mp.layout, options.then, options.then_name, options.optimality_gap
            )
    text = first.message
    infeasible = np.zeros(0, dtype=np.intp)
    if first.status is Status.INFEASIBLE:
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
    opt = staged_optimum(
        outcomes,
        first.value * scale,
        gap * scale,
        scale,
        None,
        bases,
        lambda x: (np.clip(x[: basis.size], basis.lower, basis.upper),),
        [scale, scale] + [1.0] * max(len(outcomes) - 2, 0),
    )
    if first.status is not Status.OPTIMAL:
        return dataclasses.replace(opt, message=text, infeasible=infeasible)
    return opt


def _margin_at_peak(
    r: RobotProblem,
    basis: Basis,
    phi: sps.csr_array,
    p: FloatArray,
    counted: NDArray[np.bool_],
    delta: float,
    first: StageOutcome,
    options: Options,
) -> StageOutcome:
    r"""Maximise the margin with the peak kept: the margin LP in ``(u, t, B)`` plus windows.

    With ``u = α/T`` and ``t = 1/T`` (``Λu = 1``), a window row ``Wα + t_w T ≤ Z̄`` divided by
    ``T`` reads ``W u + t_w − Z̄ t ≤ 0``, linear once ``Z̄`` is the kept optimum
    ``Z̄* (1 + gap)``. Window rows are all added at once (one robot: ``Σ m²`` of them).
    """
    z_max = first.value + options.optimality_gap * abs(first.value)
    idx = np.flatnonzero(counted)
    G = sps.csr_array(sps.diags_array(r.consumption[idx]) @ phi[idx])
    marg = margin_program(G, p[idx], [basis], row_generation=options.row_generation)
    prog = marg.program
    pts = np.flatnonzero(counted & (p > 0))
    W, t_coef, _ = window_rows(r, basis, p, pts)
    n = W.shape[0]
    A = sps.hstack([W, sps.csr_array(np.full((n, 1), -z_max)), sps.csr_array((n, 1))], format="csr")
    prog = prog.with_rows(sps.csr_array(A), np.full(n, -np.inf), -t_coef)
    col_lo = prog.lp.col_lower.copy()
    col_lo[-1] = delta  # B >= δ
    prog = dataclasses.replace(prog, lp=dataclasses.replace(prog.lp, col_lower=col_lo))
    return solve_stage("margin", prog, sense=-1.0)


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
    above, below = peak_allowance(problem, tols, optimum.row_tolerance, optimum.scale)
    above += optimum.gap
    floor = rounding_floor(problem, bases[0].size)
    mtol = minmax_margin_allowance(
        problem, tols, options.min_margin, optimum.row_tolerance, optimum.scale
    )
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
