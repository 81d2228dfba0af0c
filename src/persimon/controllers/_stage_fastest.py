r"""``--then fastest``: the most laps per hour at the kept optimum.

Minimises ``Layout.rate``: ``−Σ_r t_r = −Σ_r 1/T_r`` in the Charnes–Cooper variables of the
margin LP (``t_r = 1/(T_r + Δ_r)`` with waiting), ``T`` itself for the one-robot minmax LP.
"""

from __future__ import annotations

from persimon.controllers._stages import Layout, Pivots, Program

__all__ = ["PRIMAL_FIRST", "SENSE", "extend", "start"]

PRIMAL_FIRST = True
SENSE = -1.0


def extend(program: Program, layout: Layout) -> Program | None:
    """Replace the objective by the rate cost."""
    return program.with_objective(layout.rate)


def start(program: Program, layout: Layout, x: object) -> Pivots | None:
    """None: the cost alone changes, the last basis stays primal feasible."""
    return None
