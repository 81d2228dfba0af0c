"""``--then none``: stop after the first stage (an arbitrary optimal vertex, as HiGHS returns)."""

from __future__ import annotations

from persimon.controllers._stages import Layout, Pivots, Program

__all__ = ["PRIMAL_FIRST", "SENSE", "extend", "start"]

PRIMAL_FIRST = False
SENSE = 1.0


def extend(program: Program, layout: Layout) -> Program | None:
    """No further stage."""
    return None


def start(program: Program, layout: Layout, x: object) -> Pivots | None:
    """None: there is no stage to start."""
    return None
