r"""``--then smooth``: minimise the cyclic total variation of the slowness, summed over robots.

With ``x_{r,0..J-1}`` the slowness columns of robot ``r`` (``Layout.slowness``: ``y = w/T`` in
the Charnes–Cooper variables of the margin LP, the slowness ``w`` itself in the minmax LP),

.. math::  \min \sum_r \sum_j (p_{rj} + n_{rj}), \qquad
           x_{r,j+1} - x_{r,j} = p_{rj} - n_{rj}, \quad p, n \ge 0
           \quad (x_{r,J} = x_{r,0}),

linear with two auxiliary columns and one equality row per coefficient. At an optimum
``p_{rj} n_{rj} = 0`` (lowering both by their minimum keeps the row and lowers the cost), so
``p + n = |Δx|`` and the objective is the total variation; the set of ``x`` within a kept
bound ``Σ (p + n) <= K`` is ``{x : TV(x) <= K}``, as with the textbook form ``d >= ±Δx``
(one column, two inequality rows per coefficient). The split form is the one kept because the
simplex needs fewer pivots on it: on the scenario of ``bench_cli_e2e.py`` 573 against 762
iterations for this stage, 109 against 219 for the tie-break after it (docs/controllers.md).

It also has a primal feasible start at the last answer (:func:`start`): row ``j`` leaves the
basis and ``p_j`` enters if ``Δx_j >= 0``, else ``n_j``; the primal simplex then begins in its
phase 2 there, where HiGHS's own extension (the new rows basic at activities ``Δx_j``, each
outside its bounds ``[0, 0]``) leaves the dual simplex one infeasible row per coefficient to
repair (``bench_cli_e2e.py``: 351 primal against 628 dual iterations, 7 against 13 ms).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import Csr
from persimon.controllers._stages import Layout, Pivots, Program

__all__ = ["PRIMAL_FIRST", "SENSE", "difference_rows", "extend", "start"]

PRIMAL_FIRST = False  # new rows; with the exchange of :func:`start` the run starts primal
SENSE = 1.0


def _runs(layout: Layout) -> list[np.ndarray]:
    """The cyclic slowness sequences that have a variation (more than one coefficient)."""
    return [np.asarray(c, dtype=np.intp) for c in layout.slowness if np.size(c) > 1]


def difference_rows(runs: list[np.ndarray], first_aux: int, n_col: int) -> Csr:
    """Rows ``x_next(j) − x_j − p_j + n_j`` for every entry of every cyclic run.

    ``runs[k]``: the columns of one cyclic sequence ``x``; ``p`` takes the columns
    ``first_aux + (0 .. k − 1)`` in run order and ``n`` the ``k`` after them (``k`` entries in
    all). With each row ``= 0``, ``p − n = Δx``.
    """
    k = sum(c.size for c in runs)
    rows, cols, vals = [], [], []
    r0 = 0
    for c in runs:
        idx = r0 + np.arange(c.size)
        p = first_aux + idx
        rows += [idx, idx, idx, idx]
        cols += [np.roll(c, -1), c, p, p + k]
        vals += [np.ones(c.size), -np.ones(c.size), -np.ones(c.size), np.ones(c.size)]
        r0 += c.size
    if not r0:
        return Csr.empty(0, n_col)
    return Csr.from_coo(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals),
                        (r0, n_col))


def extend(program: Program, layout: Layout) -> Program | None:
    """Add ``p − n = Δx``, ``p, n >= 0`` per coefficient and minimise ``Σ (p + n)``."""
    cols = _runs(layout)
    k = sum(c.size for c in cols)
    if k == 0:
        return None
    n0 = program.n_col
    prog = program.with_columns(np.zeros(2 * k), np.full(2 * k, np.inf))
    A = difference_rows(cols, n0, prog.n_col)
    cost = np.zeros(prog.n_col)
    cost[n0:] = 1.0
    return prog.with_rows(A, np.zeros(k), np.zeros(k)).with_objective(cost)


def start(program: Program, layout: Layout, x: NDArray[np.float64]) -> Pivots | None:
    """The basis exchange that makes ``x`` (the answer on ``program``) a primal feasible start
    of :func:`extend`'s program.

    Each difference row leaves the basis and ``p_j`` enters (``= Δx_j``) where
    ``Δx_j = x_next(j) − x_j >= 0``, else ``n_j`` (``= −Δx_j``): every row then holds with
    ``p, n >= 0`` and every other value as it was. ``p_j`` and ``n_j`` appear in row ``j``
    only, so the new basis matrix is the old one bordered by one ``±1`` per new row (block
    triangular, nonsingular).
    """
    cols = _runs(layout)
    if not cols:
        return None
    k = sum(c.size for c in cols)
    n0, r0 = program.n_col, program.lp.A.shape[0]
    delta = np.concatenate([x[np.roll(c, -1)] - x[c] for c in cols])
    j = np.arange(k)
    return r0 + j, np.where(delta >= 0, n0 + j, n0 + k + j)
