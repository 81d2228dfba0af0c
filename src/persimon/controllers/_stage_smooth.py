r"""``--then smooth``: minimise the cyclic total variation of the slowness, summed over robots.

With ``x_{r,0..J-1}`` the slowness columns of robot ``r`` (``Layout.slowness``: ``y = w/T`` in
the Charnes–Cooper variables of the margin LP, the slowness ``w`` itself in the minmax LP),

.. math::  \min \sum_r \sum_j d_{rj}, \qquad
           d_{rj} \ge x_{r,j+1} - x_{r,j}, \quad d_{rj} \ge x_{r,j} - x_{r,j+1}
           \quad (x_{r,J} = x_{r,0}),

linear with one auxiliary column and two rows per coefficient.
"""

from __future__ import annotations

import numpy as np

from persimon.controllers._stages import Layout, Program, variation_rows

__all__ = ["PRIMAL_FIRST", "SENSE", "extend"]

PRIMAL_FIRST = False
SENSE = 1.0


def extend(program: Program, layout: Layout) -> Program | None:
    """Add ``d ≥ |Δx|`` per coefficient and minimise ``Σ d``."""
    cols = [np.asarray(c, dtype=np.intp) for c in layout.slowness if np.size(c) > 1]
    k = sum(c.size for c in cols)
    if k == 0:
        return None
    n0 = program.n_col
    prog = program.with_columns(np.zeros(k), np.full(k, np.inf))
    starts = n0 + np.cumsum([0, *(c.size for c in cols)])
    aux = [np.arange(a, a + c.size) for a, c in zip(starts, cols, strict=False)]
    A = variation_rows(cols, aux, prog.n_col)
    cost = np.zeros(prog.n_col)
    cost[n0:] = 1.0
    r0 = A.shape[0]
    return prog.with_rows(A, np.zeros(r0), np.full(r0, np.inf)).with_objective(cost)
