"""The interface every LP objective implements (strategies looked up by name in ``_solve``).

An objective module (``_objective_margin``, ``_objective_minmax``, ...) exposes three functions
with the signatures of :class:`Objective`:

* ``check(problem, options)`` raises :class:`~persimon.errors.InputError` for options or limits
  the objective cannot take (before any LP is built);
* ``optimise(problem, bases, phis, counted, options) -> Optimum`` builds and solves its LPs
  (the first stage and any later stage) and returns the basis coefficients of every robot;
* ``verify(problem, profiles, slack, optimum, options) -> Verdict`` judges the rendered
  profiles from figures recomputed independently of the LP (``_verify``).

``_solve.solve`` does what is common: validation, the "alone" diagnosis, building the bases and
``Φ``, rendering, the rendering check of smooth bases and the :class:`Solution`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import Csr
from persimon.controllers._basis import Basis
from persimon.controllers._highs import SolverTolerances, Status
from persimon.controllers._problem import ControlProblem
from persimon.controllers._stages import Then
from persimon.motion import SpeedProfile

__all__ = ["Objective", "Optimum", "Options", "Verdict"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Options:
    """What ``solve`` passes through to an objective (validated by ``solve``)."""

    min_margin: float = 0.0
    row_generation: bool | None = None
    #: The ``--then`` stage module (None: no stage after the first) and its name.
    then: Then | None = None
    then_name: str = "none"
    #: ``--optimality-gap``: relative room left to each kept objective.
    optimality_gap: float = 1e-6


@dataclass(frozen=True, eq=False)
class Optimum:
    """An objective's LP outcome: coefficients per robot and the LP's first-stage value."""

    status: Status
    message: str
    coefficients: tuple[FloatArray, ...]
    value: float
    stats: dict[str, Any] = field(default_factory=dict)
    infeasible: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    #: HiGHS's tolerances over every solve behind ``coefficients`` (None: not from HiGHS).
    tolerances: SolverTolerances | None = None
    #: Candidate rows left out of the final LP are violated by at most this.
    row_tolerance: float = 0.0
    #: How far below (margin) or above (peak) ``value`` later stages may move it (absolute).
    gap: float = 0.0
    #: The factor the LP's field-unit rows were divided by (``p``, ``c`` scaled to ~1).
    scale: float = 1.0


@dataclass(frozen=True, eq=False)
class Verdict:
    """The objective's judgement of the rendered profiles (recomputed, not LP) figures."""

    status: Status
    message: str
    peak: float | None
    points: NDArray[np.intp]


class Objective(Protocol):
    """The functions an objective module exposes (a module satisfies this protocol)."""

    def check(self, problem: ControlProblem, options: Options) -> None: ...

    def optimise(
        self,
        problem: ControlProblem,
        bases: list[Basis],
        phis: list[Csr],
        counted: NDArray[np.bool_],
        options: Options,
    ) -> Optimum: ...

    def verify(
        self,
        problem: ControlProblem,
        profiles: list[SpeedProfile],
        bases: list[Basis],
        slack: FloatArray,
        optimum: Optimum,
        options: Options,
    ) -> Verdict: ...
