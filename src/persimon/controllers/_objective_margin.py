"""The ``margin`` objective: maximise the stability margin, any number of robots (theory §4.1).

Implements the :class:`~persimon.controllers._objective.Objective` interface; the LP itself is
in ``_margin``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import Csr, hstack
from persimon.controllers._basis import Basis
from persimon.controllers._diagnose import name_points
from persimon.controllers._highs import SolverTolerances, Status
from persimon.controllers._margin import MarginProgram, margin_program
from persimon.controllers._objective import Optimum, Options, Verdict
from persimon.controllers._prefix import uses_prefix
from persimon.controllers._prefix_stages import prefix_staged_optimum
from persimon.controllers._problem import ControlProblem
from persimon.controllers._stages import (
    Session,
    StageOutcome,
    keep_first,
    prefetch_tie_cost,
    refine,
)
from persimon.controllers._tolerance import margin_allowance, rounding_floor
from persimon.controllers._verify import counted_points
from persimon.errors import InputError
from persimon.motion import SpeedProfile

__all__ = ["check", "optimise", "point_rows", "staged_optimum", "verify"]

FloatArray = NDArray[np.float64]


def point_rows(problem: ControlProblem, phis: list[Csr], idx: NDArray[np.intp]) -> Csr:
    """``[c_1 Φ_1, ..., c_n Φ_n]`` restricted to the points ``idx``."""
    every = idx.size == problem.n_points
    blocks = []
    for r, ph in zip(problem.robots, phis, strict=True):
        sub = ph if every else ph.take_rows(idx)
        blocks.append(sub.scale_rows(r.consumption if every else r.consumption[idx]))
    return hstack(blocks)


def check(problem: ControlProblem, options: Options) -> None:
    """Refuse a ``--min-margin`` (meaningless here) and ``v_min = 0`` (unbounded period)."""
    if options.min_margin > 0:
        # The margin objective already maximises the margin; a floor there was silently ignored.
        msg = (
            f"--min-margin {options.min_margin:g} applies to --objective minmax only; the margin "
            "objective maximises the margin (check stability_margin in the result instead)"
        )
        raise InputError(msg)
    for r in problem.robots:
        if np.any(r.v_min <= 0):
            j = int(np.flatnonzero(r.v_min <= 0)[0])
            msg = (
                f"robots[{r.index}].speed.min must be > 0 m/s for the margin objective "
                f"(got {r.v_min[j]:g} on piece {j}): with a zero minimum speed the "
                f"margin LP lets the period grow without bound (stopping on a point "
                f"forever); give a positive minimum speed"
            )
            raise InputError(msg)


def optimise(
    problem: ControlProblem,
    bases: list[Basis],
    phis: list[Csr],
    counted: NDArray[np.bool_],
    options: Options,
) -> Optimum:
    """Solve the margin LP on the counted points, then ``options.then`` and the tie-break.

    Point rows are divided by ``s = max(p, c)`` so that they are of order one whatever the
    units of the field (HiGHS's tolerances are absolute).
    """
    if uses_prefix(bases, problem.n_points):  # prefix-time rows, O(arcs) per point (_prefix)
        return prefix_staged_optimum(problem, bases, counted, options)
    idx = np.flatnonzero(counted)
    G = point_rows(problem, phis, idx)
    p = problem.production[idx]
    scale = max(float(np.max(p, initial=0.0)), float(np.max(np.abs(G.data), initial=0.0)))
    scale = scale if scale > 0 else 1.0
    mp = margin_program(
        G.divided(scale),
        p / scale,
        bases,
        row_generation=options.row_generation,
        waiting=np.asarray(problem.waiting),
    )
    session = Session(mp.program)
    if options.then is not None:
        prefetch_tie_cost()  # overlaps the first stage's HiGHS run
    first = session.solve("margin", mp.program, sense=-1.0)
    outcomes = [first]
    gap = 0.0
    if first.status is Status.OPTIMAL and options.then is not None:
        kept, gap = keep_first(mp.program, first, options.optimality_gap)
        # The smoothing stage's primal start pays on cells (docs/controllers.md "Solver");
        # on B-splines it was even, so they keep HiGHS's own start and its path.
        cells = all(b.is_cells for b in bases)
        outcomes += refine(session, kept, mp.layout, options.then, options.then_name,
                           options.optimality_gap, exchange=cells)
    return staged_optimum(outcomes, first.value * scale, gap * scale, scale, mp, bases, None)


def staged_optimum(
    outcomes: list[StageOutcome],
    value: float,
    gap: float,
    scale: float,
    mp: MarginProgram | None,
    bases: list[Basis],
    recover: Callable[[FloatArray], tuple[FloatArray, ...]] | None,
    units: list[float] | None = None,
) -> Optimum:
    """The last optimal stage's coefficients, with every stage recorded in ``stats``.

    ``units[k]`` turns stage ``k``'s value back into field units (the LPs' field-unit rows
    were divided by ``scale``); default: the first stage ``× scale``, the others as they are.
    """
    units = units or [scale] + [1.0] * (len(outcomes) - 1)
    first = outcomes[0]
    ok = [o for o in outcomes if o.status is Status.OPTIMAL]
    tols = first.tolerances
    for o in ok[1:]:
        tols = tols.worst(o.tolerances)
    stats: dict[str, object] = {
        "rows_used": int(ok[-1].active.size) if ok else int(first.active.size),
        "rows_distinct": mp.n_distinct if mp is not None else first.active.size,
        "rounds": sum(o.rounds for o in outcomes),
        "iterations": sum(o.iterations for o in outcomes),
        "lp_seconds": sum(o.seconds for o in outcomes),
        "stages": [
            {
                "stage": o.name,
                "status": o.status.value,
                "message": o.message,
                "objective": o.value * units[k],
                "seconds": o.seconds,
            }
            for k, o in enumerate(outcomes)
        ],
    }
    if first.status is not Status.OPTIMAL:
        return Optimum(first.status, first.message, (), float("nan"), stats)
    last = ok[-1]
    if mp is not None:
        coefs, _ = mp.recover(last.x, bases)
    else:
        assert recover is not None
        coefs = recover(last.x)
    # Stages after the first keep it within ``gap`` only if the last one is one of them.
    row_tol = max(o.row_tolerance for o in ok) * scale
    return Optimum(
        Status.OPTIMAL,
        first.message,
        coefs,
        value,
        stats,
        tolerances=tols,
        row_tolerance=row_tol,
        gap=gap if len(ok) > 1 else 0.0,
        scale=scale,
    )


def verify(
    problem: ControlProblem,
    profiles: list[SpeedProfile],
    bases: list[Basis],
    slack: FloatArray,
    optimum: Optimum,
    options: Options,
) -> Verdict:
    """The recomputed margin must be within HiGHS's tolerances of the LP's; ``<= 0`` is INFEASIBLE.

    With later stages the LP's ``B`` may have moved down by up to ``optimum.gap`` from the
    first-stage optimum ``optimum.value``.
    """
    mask = counted_points(problem)
    margin = float(np.min(slack[mask]))
    lp_value = optimum.value
    tols = optimum.tolerances or SolverTolerances(0.0, 0.0, 0)
    below, above = margin_allowance(problem, tols, optimum.row_tolerance, optimum.scale)
    below += optimum.gap
    none = np.zeros(0, dtype=np.intp)
    if margin < lp_value - below or margin > lp_value + above:
        off = lp_value - below - margin if margin < lp_value - below else margin - lp_value - above
        msg = (
            f"verification failed: the margin recomputed from the returned speeds is "
            f"{margin:.9g} but the LP reported {lp_value:.9g}; HiGHS's tolerances (primal "
            f"{tols.primal:.3g}, dual {tols.dual:.3g}) allow [{lp_value - below:.9g}, "
            f"{lp_value + above:.9g}], exceeded by {off:.3g}"
        )
        return Verdict(Status.ERROR, msg, None, none)
    floor = rounding_floor(problem, sum(b.size for b in bases))
    if margin <= floor:
        bad = np.flatnonzero(mask & (slack <= floor))
        bad = bad[np.argsort(slack[bad])]
        msg = (
            f"no controller within the speed limits stabilises every point at once: the "
            f"best margin is {margin:.6g} <= 0 field units/s; points that cannot be "
            f"stabilised together: {name_points(problem, bad)}; limits binding at the "
            f"optimum: {binding_limits(problem, bases, optimum.coefficients)} — lower the "
            f"minimum speeds, raise the consumption or add coverage"
        )
        return Verdict(Status.INFEASIBLE, msg, None, bad)
    binding = np.flatnonzero(mask & (slack <= margin + below - optimum.gap + floor))
    return Verdict(Status.OPTIMAL, "verified", None, binding)


def binding_limits(
    problem: ControlProblem, bases: list[Basis], coefs: tuple[FloatArray, ...]
) -> str:
    """The robots whose ``v_min`` binds at the optimum, for the infeasibility message."""
    parts = []
    for r, b, a in zip(problem.robots, bases, coefs, strict=True):
        at_min = np.isfinite(b.upper) & (a >= b.upper * (1 - 1e-9))
        if at_min.any():
            parts.append(
                f"robots[{r.index}].speed.min ({r.name}, {int(at_min.sum())} of "
                f"{b.size} cells at v_min = {float(np.max(r.v_min)):.6g} m/s)"
            )
    return "; ".join(parts) if parts else "none at v_min (the coverage itself conflicts)"
