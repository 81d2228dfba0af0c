"""The ``margin`` objective: maximise the stability margin, any number of robots (theory §4.1).

Implements the :class:`~persimon.controllers._objective.Objective` interface; the LP itself is
in ``_margin``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from persimon.controllers._basis import Basis
from persimon.controllers._diagnose import name_points
from persimon.controllers._highs import Status
from persimon.controllers._margin import solve_margin_lp
from persimon.controllers._objective import Optimum, Options, Verdict
from persimon.controllers._prefix import prefix_optimum, uses_prefix
from persimon.controllers._problem import ControlProblem
from persimon.controllers._tolerance import verify_tolerance
from persimon.controllers._verify import counted_points
from persimon.errors import InputError
from persimon.motion import SpeedProfile

__all__ = ["check", "optimise", "point_rows", "verify"]

FloatArray = NDArray[np.float64]


def point_rows(
    problem: ControlProblem, phis: list[sps.csr_array], idx: NDArray[np.intp]
) -> sps.csr_array:
    """``[c_1 Φ_1, ..., c_n Φ_n]`` restricted to the points ``idx``."""
    every = idx.size == problem.n_points
    blocks = []
    for r, ph in zip(problem.robots, phis, strict=True):
        sub = sps.csr_array(ph if every else ph[idx])
        c = r.consumption if every else r.consumption[idx]
        # Row scaling in place of a diagonal product: one multiply per non-zero.
        sub.data = sub.data * np.repeat(c, np.diff(sub.indptr))
        blocks.append(sub)
    return sps.csr_array(sps.hstack(blocks, format="csr"))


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
    phis: list[sps.csr_array],
    counted: NDArray[np.bool_],
    options: Options,
) -> Optimum:
    """Solve the margin LP on the counted points."""
    if uses_prefix(bases, problem.n_points):  # prefix-time rows, O(arcs) per point (_prefix)
        return prefix_optimum(problem, bases, counted, options)
    idx = np.flatnonzero(counted)
    G = point_rows(problem, phis, idx)
    res = solve_margin_lp(
        G,
        problem.production[idx],
        bases,
        row_generation=options.row_generation,
        waiting=np.asarray(problem.waiting),
    )
    stats = {
        "rows_used": res.rows_used,
        "rows_distinct": res.rows_total,
        "rounds": res.rounds,
        "iterations": res.iterations,
        "lp_seconds": res.seconds,
    }
    return Optimum(res.status, res.message, res.coefficients, res.margin, stats)


def verify(
    problem: ControlProblem,
    profiles: list[SpeedProfile],
    bases: list[Basis],
    slack: FloatArray,
    optimum: Optimum,
    options: Options,
) -> Verdict:
    """The recomputed margin must match the LP's; a best margin ``<= 0`` is INFEASIBLE."""
    mask = counted_points(problem)
    margin = float(np.min(slack[mask]))
    lp_value = optimum.value
    tol = verify_tolerance(problem, lp_value)
    none = np.zeros(0, dtype=np.intp)
    if abs(margin - lp_value) > tol:
        msg = (
            f"verification failed: the margin recomputed from the returned speeds is "
            f"{margin:.9g} but the LP reported {lp_value:.9g} (tolerance {tol:.3g})"
        )
        return Verdict(Status.ERROR, msg, None, none)
    if margin <= tol:
        bad = np.flatnonzero(mask & (slack <= tol))
        bad = bad[np.argsort(slack[bad])]
        msg = (
            f"no controller within the speed limits stabilises every point at once: the "
            f"best margin is {margin:.6g} <= 0 field units/s; points that cannot be "
            f"stabilised together: {name_points(problem, bad)}; limits binding at the "
            f"optimum: {binding_limits(problem, bases, optimum.coefficients)} — lower the "
            f"minimum speeds, raise the consumption or add coverage"
        )
        return Verdict(Status.INFEASIBLE, msg, None, bad)
    binding = np.flatnonzero(mask & (slack <= margin + verify_tolerance(problem, margin)))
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
