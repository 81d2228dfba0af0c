r"""How far a recomputed figure may differ from the LP's: HiGHS's tolerances × the row scale.

The derivation is in docs/controllers.md ("Verification tolerance"). In short, HiGHS's
"optimal" means every row and bound of the unscaled model holds to ``ε_p`` (primal
feasibility tolerance) and every reduced cost to ``ε_d``; pushing those residuals through the
recovery ``α = clip(y/t)`` and the exact ratio ``cτ/T`` gives, for the margin LP,

.. math::

    B_\text{true} \ge B_\text{LP} - ε_p\,(1 + κ) - ε_\text{rg}, \qquad
    κ = \max_q \sum_{r \text{ covering } q} c_r(q)\,\bigl(\ell_r(q) + 1 + L_r\bigr),

(``ℓ_r(q)`` the covered length, the 1-norm of the row ``c_r Φ_r(q)`` for every basis, since the
basis functions are a non-negative partition of unity; ``1 + L_r`` from the normalisation row
``Λ y = 1`` and the clipped box rows), and ``B_true ≤ B_LP + ε_d · n_col · R`` above, with ``R``
the largest range of a variable or row activity.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon.controllers._highs import SolverTolerances
from persimon.controllers._overlap import ArcsLike
from persimon.controllers._problem import ControlProblem, RobotProblem

__all__ = [
    "REL_TOL",
    "margin_allowance",
    "minmax_margin_allowance",
    "peak_allowance",
    "rounding_floor",
    "rounding_floor_of",
    "scenario_rounding_floor",
]

FloatArray = NDArray[np.float64]

#: Relative accuracy the piecewise-constant rendering of a smooth basis must keep (per cell).
REL_TOL = 1e-6


def covered_length(arcs: ArcsLike) -> FloatArray:
    """``ℓ(q)`` (m): total length of every point's coverage arcs."""
    indptr = np.asarray(arcs.indptr, dtype=np.intp)
    lengths = np.asarray(arcs.end, dtype=np.float64) - np.asarray(arcs.start, dtype=np.float64)
    owner = np.repeat(np.arange(int(arcs.n_points)), np.diff(indptr))
    out = np.bincount(owner, weights=lengths, minlength=int(arcs.n_points))
    return np.asarray(out, dtype=np.float64)


def _fastest_period(r: RobotProblem) -> float:
    """``T_min = ∫ ds / v_max`` (s), the shortest lap the limits allow."""
    return float(np.diff(r.limit_breakpoints) @ (1.0 / r.v_max))


def _field_scale(production: Any, consumptions: Iterable[Any]) -> float:
    """``Σ_r max c_r + max p`` (field units/s): bounds every point row's activity."""
    return float(np.max(np.asarray(production), initial=0.0)) + sum(
        float(np.max(np.asarray(c), initial=0.0)) for c in consumptions
    )


def _scale(problem: ControlProblem) -> float:
    """:func:`_field_scale` of a control problem."""
    return _field_scale(problem.production, (r.consumption for r in problem.robots))


def margin_allowance(
    problem: ControlProblem, tol: SolverTolerances, row_tolerance: float, scale: float = 1.0
) -> tuple[float, float]:
    """``(below, above)``: how far the true margin may lie below / above the LP's ``B``.

    ``scale``: the point rows (and ``B``) were divided by it before HiGHS saw them, so their
    own residual ``ε_p`` is ``ε_p · scale`` here; ``row_tolerance`` is already in field units/s.
    """
    kappa = np.zeros(problem.n_points)
    for r in problem.robots:
        ell = covered_length(r.arcs)
        kappa += np.where(ell > 0, r.consumption * (ell + 1.0 + r.length), 0.0)
    below = tol.primal * (scale + float(np.max(kappa, initial=0.0))) + row_tolerance
    # Ranges in the Charnes–Cooper variables: t_r <= 1/T_min, y_rj <= t_r / v_min, |B| and
    # every point row's activity <= Σ c + p.
    # (in the LP's scaled units, hence the final factor ``scale``).
    ranges = [_scale(problem) / scale]
    for r in problem.robots:
        t_max = 1.0 / _fastest_period(r)
        ranges += [t_max, t_max / float(np.min(r.v_min))]
    return below, below + tol.dual * tol.columns * max(ranges) * scale


def peak_allowance(
    problem: ControlProblem, tol: SolverTolerances, row_tolerance: float, scale: float = 1.0
) -> tuple[float, float]:
    """``(above, below)``: how far the exact peak may lie above / below the LP's ``Z̄`` (minmax).

    A window row ``W α + t_w T − Z̄ <= 0`` has 1-norm at most ``(p + c) L`` in ``α`` and
    ``t_w <= p``; ``α`` is clipped by at most ``ε_p`` and ``T = Λα`` holds to ``ε_p``, so the
    exact window value exceeds ``Z̄`` by at most ``ε_p (1 + (p + c) L + p (1 + L))``, in the
    LP's units (``p``, ``c`` divided by ``scale``), so times ``scale`` here.
    """
    r = problem.robots[0]
    p = float(np.max(problem.production, initial=0.0)) / scale
    c = float(np.max(r.consumption, initial=0.0)) / scale
    above = tol.primal * (1.0 + (p + c) * r.length + p * (1.0 + r.length)) * scale
    above += row_tolerance
    # Ranges: α_j <= 1/v_min (or, with v_min = 0, the slowest lap any window row allows is
    # not bounded a priori: use the LP's own period scale), T and Z̄ in field-unit rows.
    finite = r.v_min > 0
    slow = float(np.max(1.0 / r.v_min[finite])) if finite.all() else 1.0 / float(np.min(r.v_max))
    t_scale = slow * r.length
    ranges = [slow, t_scale, (p + c) * t_scale]
    return above, above + tol.dual * tol.columns * max(ranges) * scale


def minmax_margin_allowance(
    problem: ControlProblem,
    tol: SolverTolerances,
    min_margin: float,
    row_tolerance: float,
    scale: float = 1.0,
) -> float:
    """How far the recomputed margin may fall below ``δ`` when the LP kept ``cΦα ≥ (p + δ)T``."""
    r = problem.robots[0]
    p = float(np.max(problem.production, initial=0.0)) / scale
    c = float(np.max(r.consumption, initial=0.0)) / scale
    d = min_margin / scale
    ell = float(np.max(covered_length(r.arcs), initial=0.0))
    resid = tol.primal * (1.0 + c * ell + (p + d) * (1.0 + r.length)) * scale + row_tolerance
    return resid / _fastest_period(r)


def rounding_floor(problem: ControlProblem, cells: int) -> float:
    """Rounding error of the recomputed slack (``cells`` summed times, float64)."""
    return rounding_floor_of(_scale(problem), cells)


def scenario_rounding_floor(scenario: Any, profiles: Iterable[Any]) -> float:
    """:func:`rounding_floor_of` for the slack of ``profiles`` recomputed on a Scenario.

    One term per cell of every robot: a drivable motion counts its cell profile's cells (its
    ramps are summed in closed form within them).
    """
    scale = _field_scale(scenario.points.production, (r.consumption for r in scenario.robots))
    cells = sum(int(np.size(getattr(p, "profile", p).speed)) for p in profiles)
    return rounding_floor_of(scale, cells)


def rounding_floor_of(scale: float, terms: int) -> float:
    """Rounding error of a float64 sum of ``terms`` terms each at most ``scale`` in size.

    ``64 ε · terms · scale``: the recomputed slack ``Σ c τ/T − p`` sums one term per cell,
    each bounded by ``scale`` (``Σ_r max c_r + max p``); 64 covers the division and the
    accumulated products with room to spare.
    """
    return float(64 * np.finfo(np.float64).eps * max(terms, 1) * scale)
