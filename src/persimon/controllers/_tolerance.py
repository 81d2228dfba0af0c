"""How far a recomputed figure may differ from the LP's (see docs/controllers.md)."""

from __future__ import annotations

import numpy as np

from persimon.controllers._problem import ControlProblem

__all__ = ["ABS_TOL", "REL_TOL", "verify_tolerance"]

#: Verification tolerance: relative to the figure, plus this times the scale of p and c.
REL_TOL = 1e-6
ABS_TOL = 1e-9


def verify_tolerance(problem: ControlProblem, value: float) -> float:
    scale = max(
        float(np.max(problem.production, initial=0.0)),
        max(float(np.max(r.consumption)) for r in problem.robots),
    )
    return REL_TOL * abs(value) + ABS_TOL * scale + REL_TOL * 1e-3 * scale
