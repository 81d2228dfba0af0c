r"""The minmax LP (theory §4.2) on cumulative-time variables: sparse rows on aligned cells.

The window-row LP of :mod:`persimon.controllers._minmax` in ``(α, T, Z̄)`` has rows that are
integrals of the slowness over stretches of the loop: one entry per cell under the stretch,
dense on aligned cells (thousands of cells, stretches of a lap). With one **prefix**
variable per breakpoint, the time to reach the end of cell ``k``,

.. math::  P_k = \sum_{j<k} Λ_j α_j \qquad (P_0 = 0,\; P_J = T),

the integral over ``[a, b)`` is ``F(b) − F(a)`` with ``F`` the periodic interpolation of
:func:`persimon.controllers._prefix.prefix_map` (at most four entries, two on aligned cells
where stretch ends are breakpoints), and the LP reads

.. math::

    \min_{P, \bar Z} \bar Z \quad\text{s.t.}\quad
    \text{window}_{q,s,k}(P) + t_w P_J \le \bar Z, \qquad
    c \sum_{[a,b) \in F(q)} \bigl(F(b) - F(a)\bigr) - (p + δ) P_J \ge 0,

    Λ_j / v_{\max,j} \le P_{j+1} - P_j \le Λ_j / v_{\min,j},

the same LP under the invertible change of variables ``α_j = (P_{j+1} − P_j)/Λ_j``, so the
same optimum ``Z̄*``. Rows are generated as in the dense LP (the most violated join); each
round solves a small LP in which the breakpoints no active row refers to are merged away (as
in :mod:`persimon.controllers._prefix`; a group's time is then shared among its cells within
their limits before every candidate row is checked). The first stage only: the later
stages (margin at the optimal peak, ``then``) are those of the dense formulation, so
``_objective_minmax`` uses this LP only with ``--then none`` or above
``_prefix_stages.MAX_STAGE_CELLS`` cells (where the stages are skipped and recorded so).
"""

from __future__ import annotations

import dataclasses
import time
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from persimon.controllers._basis import Basis
from persimon.controllers._highs import (
    LinearProgram,
    SolverTolerances,
    Status,
    first_rows,
    new_highs,
    pass_lp,
    status_of,
)
from persimon.controllers._minmax import window_rows
from persimon.controllers._objective import Optimum, Options
from persimon.controllers._prefix import _point_rows, prefix_map, share_group_time
from persimon.controllers._problem import ControlProblem

if TYPE_CHECKING:
    import scipy.sparse as sps
else:
    from persimon._lazy import scipy_sparse as sps

__all__ = ["prefix_minmax_optimum"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def prefix_minmax_optimum(
    problem: ControlProblem,
    bases: list[Basis],
    counted: NDArray[np.bool_],
    options: Options,
    *,
    tolerance: float = 1e-9,
    initial_rows: int = 250,
    max_rounds: int = 200,
) -> Optimum:
    """The minmax objective's first-stage :class:`Optimum` from prefix rows (one robot).

    Field-unit rows are divided by ``s = max(p, c)`` as in the dense formulation; the value
    returned is ``Z̄*`` in field units.
    """
    t0 = time.perf_counter()
    r0 = problem.robots[0]
    basis = bases[0]
    J = basis.size
    scale = max(float(np.max(problem.production, initial=0.0)), float(np.max(r0.consumption)))
    scale = scale if scale > 0 else 1.0
    r = dataclasses.replace(r0, consumption=np.asarray(r0.consumption) / scale)
    p = problem.production / scale
    delta = options.min_margin / scale
    knots = np.asarray(basis.knots, dtype=np.float64)
    L = float(basis.length)
    # window_rows only integrates stretches: on prefix columns an integral is F(b) − F(a).
    on_prefix = SimpleNamespace(size=J, integrate=lambda lo, hi: prefix_map(knots, L, lo, hi))
    pts = np.flatnonzero(counted & (p > 0))
    W, t_coef, _ = window_rows(r, on_prefix, p, pts)  # type: ignore[arg-type]
    R = W.shape[0]
    e_T = sps.csr_array((np.ones(R), (np.arange(R), np.full(R, J - 1))), shape=(R, J))
    win = sps.hstack([W + sps.diags_array(t_coef) @ e_T, sps.csr_array(-np.ones((R, 1)))],
                     format="csr")
    stab_pts = np.flatnonzero(counted & (p + delta > 0))
    k = stab_pts.size
    scaled = dataclasses.replace(problem, robots=(r,))
    G = _point_rows(scaled, [basis], stab_pts)  # c Σ (F(b) − F(a)) per point
    e_Tk = sps.csr_array(((p[stab_pts] + delta), (np.arange(k), np.full(k, J - 1))),
                         shape=(k, J))
    stab = sps.hstack([sps.csr_array(G - e_Tk), sps.csr_array((k, 1))], format="csr")
    C = sps.csr_array(sps.vstack([stab, win], format="csr"))
    lo = np.concatenate((np.zeros(k), np.full(R, -np.inf)))
    hi = np.concatenate((np.full(k, np.inf), np.zeros(R)))
    lam = np.asarray(basis.Lambda, dtype=np.float64)
    n_cand = C.shape[0]
    row_generation = options.row_generation
    if row_generation is None:
        # Small restricted LPs are what makes the prefix rows fast: generate from few rows.
        row_generation = n_cand > initial_rows
    if row_generation and n_cand > initial_rows:
        # As the dense LP: the rows that bind hardest at v = v_max everywhere, plus a sample.
        x_ref = np.append(np.cumsum(lam * basis.lower), 0.0)
        v_ref = _violation(C, lo, hi, x_ref)
        active = first_rows(-v_ref, initial_rows)
    else:
        active = np.arange(n_cand)
    in_active = np.zeros(n_cand, dtype=bool)
    in_active[active] = True
    row_tol = tolerance * max(1.0, float(lam @ basis.lower))  # rows are ~1 × seconds
    rounds = iterations = 0
    while True:
        # Each round a small LP: only the breakpoints the active rows refer to are kept.
        h, kept, groups = _restricted(C[active], lo[active], hi[active], basis)
        h.run()
        rounds += 1
        iterations += int(h.getInfo().simplex_iteration_count)
        status, text = status_of(h)
        if status is not Status.OPTIMAL:
            break
        x = np.asarray(h.getSolution().col_value, dtype=np.float64)
        group_time = np.diff(np.concatenate(([0.0], x[: kept.size])))
        # Solver noise can put α a hair outside its box; the box is the speed limit.
        alpha = np.clip(share_group_time(group_time, groups, lam, basis.lower, basis.upper),
                        basis.lower, basis.upper)
        z = float(x[-1])
        v = _violation(C, lo, hi, np.append(np.cumsum(lam * alpha), z))
        new = np.flatnonzero((v > row_tol) & ~in_active)
        if new.size == 0:
            break
        if rounds >= max_rounds:
            status, text = Status.LIMIT, f"row generation stopped after {rounds} rounds"
            break
        k = max(initial_rows, active.size)
        if new.size > k:
            new = new[np.argpartition(-v[new], k)[:k]]
        in_active[new] = True
        active = np.flatnonzero(in_active)
    stats = {
        "rows_used": int(active.size),
        "rows_distinct": n_cand,
        "rounds": rounds,
        "iterations": iterations,
        "lp_seconds": time.perf_counter() - t0,
        "formulation": "prefix",
    }
    if status is not Status.OPTIMAL:
        return Optimum(status, text, (np.zeros(0),), float("nan"), stats)
    # HiGHS's own tolerances on the last LP; rows left out hold to row_tol.
    tols = SolverTolerances.of(h, int(h.getNumCol()))
    left_out = row_tol if active.size < n_cand else 0.0
    return Optimum(
        Status.OPTIMAL, text, (alpha,), z * scale, stats, tolerances=tols,
        row_tolerance=left_out * scale, scale=scale,
    )


def _restricted(
    C: sps.csr_array, lo: FloatArray, hi: FloatArray, basis: Basis
) -> tuple[Any, IntArray, IntArray]:
    """HiGHS holding the rows ``C`` with the breakpoints they do not refer to merged away.

    Columns: the kept ``P`` (always ``P_J = T``), then ``Z̄``. The cells between two kept
    breakpoints form a group whose time lies in the sum of their boxes (the Minkowski sum of
    the boxes, so nothing is lost: no row can tell how a group's time is shared). Returns the
    instance, the kept columns and each cell's group.
    """
    J = basis.size
    used = np.zeros(J + 1, dtype=bool)
    used[C.indices] = True
    used[J - 1] = True
    kept = np.flatnonzero(used[:J])  # column c is P_{c+1}
    m = kept.size
    # Cell j ends at knot j + 1 (column j): its group is the first kept column >= j.
    groups = np.searchsorted(kept, np.arange(J), side="left").astype(np.intp)
    lam = np.asarray(basis.Lambda, dtype=np.float64)
    upper = np.asarray(basis.upper, dtype=np.float64)
    finite = np.isfinite(upper)
    glo = np.bincount(groups, weights=lam * basis.lower, minlength=m)
    ghi = np.bincount(groups, weights=np.where(finite, lam * upper, 0.0), minlength=m)
    ghi[np.bincount(groups, weights=(~finite).astype(float), minlength=m) > 0] = np.inf
    # Group g's time is P_(end of g) − P_(end of g − 1) (P_0 = 0 has no column).
    g = np.arange(m)
    box = sps.csr_array(
        (np.concatenate((np.ones(m), -np.ones(m - 1))),
         (np.concatenate((g, g[1:])), np.concatenate((g, g[:-1])))),
        shape=(m, m + 1),
    )
    cols = np.append(kept, J)
    rows = sps.csr_array(C[:, cols])
    cost = np.zeros(m + 1)
    cost[m] = 1.0  # minimise Z̄
    lp = LinearProgram(
        cost, np.zeros(m + 1), np.full(m + 1, np.inf),
        sps.csr_array(sps.vstack([box, rows], format="csr")),
        np.concatenate((glo, lo)), np.concatenate((ghi, hi)),
    )
    h = new_highs()
    pass_lp(h, lp)
    return h, kept, groups


def _violation(C: sps.csr_array, lo: FloatArray, hi: FloatArray, x: FloatArray) -> FloatArray:
    v = C @ x
    return np.asarray(np.maximum(lo - v, v - hi), dtype=np.float64)
