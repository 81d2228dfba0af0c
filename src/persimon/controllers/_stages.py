r"""Lexicographic stages: keep each optimum within a gap, then optimise the next objective.

The first-stage LPs are massively degenerate (every cell whose points do not bind can take any
speed), so HiGHS returns an arbitrary vertex. After the first stage, ``--then`` names a
second objective (a module behind :class:`Then`, looked up in ``_solve.THEN``) optimised while
the first stays within its gap. A last tie-break, for instance the strictly convex QP

.. math::  \min \sum_{j \in \text{shape}} (x_j / \bar x_j)^2
           \quad \text{s.t. every earlier objective within its gap}

would make the optimum unique (a strictly convex function has at most one minimiser on a
convex set, and the profile is a function of the shape columns alone), so the answer would
not depend on HiGHS's pivoting, threads or presolve.

HiGHS's active-set QP solver (the obvious strictly convex choice, ``min Σ (x_j/x̄_j)²``) stops
with "Solve error" (primal infeasibilities of 1e-5) on the thin feasible set the kept total
variation leaves, so the tie-break is an LP with a fixed generic cost instead (:func:`tie_cost`):
its minimiser is unique with probability one over the choice of cost, and the cost is fixed.

An objective builds a :class:`Program` (its LP with candidate rows for row generation) and a
:class:`Layout` (which columns are each robot's slowness, which cost is "fastest", which
columns fix the profile), then calls :func:`solve_stage` and :func:`refine`.
"""

from __future__ import annotations

import dataclasses
import importlib
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import Csr, hstack, vstack
from persimon.controllers._highs import (
    LinearProgram,
    RowBlock,
    RowGeneration,
    SolverTolerances,
    Status,
)

if TYPE_CHECKING:
    from persimon._sparse import SparseLike

__all__ = [
    "Layout",
    "Pivots",
    "Program",
    "Session",
    "StageOutcome",
    "Then",
    "gap_of",
    "keep_first",
    "prefetch_tie_cost",
    "refine",
    "solve_stage",
    "variation_rows",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
#: A basis exchange ``(rows, cols)``: program rows that leave the basis, columns that enter.
Pivots = tuple[IntArray, IntArray]


@dataclass(frozen=True, eq=False)
class Program:
    """An LP (or QP) with optional candidate rows, as :func:`solve_with_rows` takes it.

    ``rows(idx)`` and ``violation(x)`` see only the first ``n_base`` columns; columns added by
    later stages are padded with zeros in the candidate rows.
    """

    lp: LinearProgram
    n_candidates: int
    rows: Callable[[IntArray], RowBlock]
    violation: Callable[[FloatArray], FloatArray]
    n_base: int
    initial: IntArray | None
    tolerance: float
    batch: int

    @property
    def n_col(self) -> int:
        return int(self.lp.cost.size)

    def with_columns(self, lower: FloatArray, upper: FloatArray) -> Program:
        """Append columns (zero cost, zero in every existing row)."""
        k = int(np.size(lower))
        lp = self.lp
        return dataclasses.replace(
            self,
            lp=LinearProgram(
                np.concatenate((lp.cost, np.zeros(k))),
                np.concatenate((lp.col_lower, lower)),
                np.concatenate((lp.col_upper, upper)),
                hstack([Csr.of(lp.A), Csr.empty(lp.A.shape[0], k)]),
                lp.row_lower,
                lp.row_upper,
            ),
        )

    def with_rows(self, A: Csr | SparseLike, lower: FloatArray, upper: FloatArray) -> Program:
        """Append fixed rows (``A`` over every current column)."""
        lp = self.lp
        return dataclasses.replace(
            self,
            lp=dataclasses.replace(
                lp,
                A=vstack([Csr.of(lp.A), Csr.of(A)]),
                row_lower=np.concatenate((lp.row_lower, lower)),
                row_upper=np.concatenate((lp.row_upper, upper)),
            ),
        )

    def with_objective(self, cost: FloatArray) -> Program:
        """Replace the objective."""
        return dataclasses.replace(self, lp=dataclasses.replace(self.lp, cost=np.asarray(cost)))

    def keep(self, value: float, gap: float) -> Program:
        """Add the row ``cost·x <= value + gap`` for the current (linear) objective."""
        c = self.lp.cost
        nz = np.flatnonzero(c)
        row = Csr.from_coo(np.zeros(nz.size, dtype=np.intp), nz, c[nz], (1, c.size))
        return self.with_rows(row, np.array([-np.inf]), np.array([value + gap]))


@dataclass(frozen=True)
class Layout:
    """Where an objective's LP keeps what the stages need.

    ``slowness``: per robot, the columns of its slowness coefficients in order along the path
    (cyclic). ``rate``: a cost over every column whose minimum is the most laps per hour.
    ``shape`` and ``shape_scale``: the columns that fix the profile, with an a-priori scale
    each (the tie-break minimises ``Σ (x_j / scale_j)²``).
    """

    slowness: tuple[IntArray, ...]
    rate: FloatArray
    shape: IntArray
    shape_scale: FloatArray
    #: An a-priori magnitude of ``rate·x`` (``Σ 1/T_min`` or ``T_min``).
    rate_scale: float = 1.0


@dataclass(frozen=True, eq=False)
class StageOutcome:
    """One stage's answer."""

    name: str
    status: Status
    message: str
    x: FloatArray
    value: float
    seconds: float
    tolerances: SolverTolerances
    row_tolerance: float
    active: IntArray
    rounds: int
    iterations: int


class Session:
    """A :class:`Program` lineage on one HiGHS instance: each stage warm-starts from the last.

    Programs passed to :meth:`solve` must extend the first one (columns and rows appended
    by :meth:`Program.with_columns`, :meth:`Program.with_rows`, :meth:`Program.keep`); the
    difference is appended to the running model, so the basis carries over.
    """

    def __init__(self, program: Program) -> None:
        self.rg = RowGeneration(
            program.lp,
            program.n_candidates,
            program.rows,
            program.violation,
            program.initial,
            tolerance=program.tolerance,
            batch=program.batch,
            devex=True,  # the lineage ends in the tie-break: a unique answer (RowGeneration)
            shift=True,  # the slowness boxes' lower rows as column bounds (_shift)
        )
        self.program = program
        #: The last stage's answer (in ``program``'s columns); None before the first solve.
        self.x: FloatArray | None = None

    def solve(
        self,
        name: str,
        program: Program,
        sense: float = 1.0,
        *,
        primal_first: bool = False,
        pivots: Pivots | None = None,
    ) -> StageOutcome:
        """Bring the model up to ``program`` and solve; ``value`` is ``sense × cost·x``.

        ``primal_first``: ``program`` only changes the cost and adds rows the last answer
        satisfies (:meth:`Program.keep`), so its basis is primal feasible
        (:meth:`RowGeneration.run`). ``pivots`` ``(rows, cols)``: rows of ``program`` appended
        now leave the basis and columns appended now enter it, which makes the last answer a
        primal feasible basic solution (:meth:`RowGeneration.exchange`; for instance
        ``_stage_smooth.start``); when HiGHS takes the exchange, the run starts primal too."""
        t0 = time.perf_counter()
        old = self.program
        k0, r0 = old.n_col, old.lp.A.shape[0]
        lp = program.lp
        A_new = Csr.of(lp.A).row_slice(r0) if lp.A.shape[0] > r0 else None
        self.rg.append(
            lp.col_lower[k0:],
            lp.col_upper[k0:],
            A_new,
            lp.row_lower[r0:],
            lp.row_upper[r0:],
            lp.cost,
        )
        self.program = program
        if pivots is not None:
            rows, cols = (np.asarray(v, dtype=np.intp) for v in pivots)
            n_row = lp.A.shape[0]
            if rows.size and rows.min() >= r0 and cols.min() >= k0:
                # Appended rows are the model's last (the shift drops only first-model rows).
                primal_first |= self.rg.exchange(self.rg.h.getNumRow() - n_row + rows, cols)
        rg = self.rg.run(primal_first=primal_first)
        self.x = rg.x
        return StageOutcome(
            name,
            rg.status,
            rg.message,
            rg.x,
            sense * float(lp.cost @ rg.x),
            time.perf_counter() - t0,
            rg.tolerances,
            rg.row_tolerance,
            rg.active,
            rg.rounds,
            rg.iterations,
        )


def solve_stage(name: str, program: Program, sense: float = 1.0) -> StageOutcome:
    """Solve ``program`` on its own HiGHS instance."""
    return Session(program).solve(name, program, sense)


def gap_of(value: float, relative: float, outcome: StageOutcome, cost: FloatArray) -> float:
    """Room a kept objective may lose: ``relative·|value| + ε_p ‖cost‖₁``.

    The row ``cost·x <= value + relative·|value|`` itself holds only to HiGHS's primal
    tolerance, so the objective can move by ``ε_p ‖cost‖₁`` more (the absolute floor: with
    a zero relative gap, or an optimum of 0, the previous optimum stays feasible for the next
    stage and nothing else is given away). Returns the total; :meth:`Program.keep` is given
    only the relative part.
    """
    return relative * abs(value) + outcome.tolerances.primal * max(1.0, float(np.sum(np.abs(cost))))


class Then(Protocol):
    """A ``--then`` stage module: the objective to optimise once the first is kept.

    ``SENSE``: the sign that turns the minimised ``cost·x`` into the figure recorded in
    ``stats`` (``-1`` for a maximisation written as a minimisation). ``PRIMAL_FIRST``: the
    stage only replaces the cost, so it starts with the primal simplex from the last basis.
    """

    SENSE: float
    #: The extension only changes the cost (the last answer's basis stays primal feasible).
    PRIMAL_FIRST: bool

    def extend(self, program: Program, layout: Layout) -> Program | None:
        """``program`` with this stage's objective (and any columns/rows it needs); None: stop."""
        ...

    def start(self, program: Program, layout: Layout, x: FloatArray) -> Pivots | None:
        """For ``extend(program, layout)``: the rows that leave the basis and the columns that
        enter so that ``x`` (the answer on ``program``) extended is a primal feasible basic
        solution; None: HiGHS's own extension of the basis."""
        ...


def refine(
    session: Session,
    kept: Program,
    layout: Layout,
    then: Then,
    name: str,
    relative_gap: float,
    *,
    exchange: bool = False,
) -> list[StageOutcome]:
    """``then`` on ``kept`` (every earlier objective already kept), then the tie-break QP.

    Returns the outcomes (empty for ``none``). A stage that does not reach OPTIMAL ends the
    sequence; its outcome is returned for the record and the caller keeps the last optimal
    ``x``. ``exchange``: start ``then`` from the basis exchange of ``then.start`` at the
    session's last answer (the margin LP on cells, where it was measured to pay,
    docs/controllers.md "Solver"); otherwise from HiGHS's own extension of the basis.
    """
    out: list[StageOutcome] = []
    second = then.extend(kept, layout)
    if second is None:
        return out
    pivots = then.start(kept, layout, session.x) if exchange and session.x is not None else None
    o2 = session.solve(name, second, then.SENSE, primal_first=then.PRIMAL_FIRST, pivots=pivots)
    out.append(o2)
    if o2.status is not Status.OPTIMAL:
        return out
    raw = float(second.lp.cost @ o2.x)
    kept2 = second.keep(raw, relative_gap * abs(raw))
    tie = kept2.with_objective(tie_cost(layout, kept2.n_col))
    out.append(session.solve("tie-break", tie, primal_first=True))
    return out


def variation_rows(
    runs: list[IntArray], aux: list[IntArray], n_col: int
) -> Csr:
    """Rows ``a_j − σ (x_next(j) − x_j)`` for ``σ = +1`` then ``−1``, run by run (cyclic).

    ``runs[k]``: columns of one cyclic sequence ``x``; ``aux[k]``: the columns ``a_j``, one per
    entry. With each row ``>= 0`` (or ``>=`` a right-hand side) ``a_j >= |Δx_j|``, the auxiliary
    columns of a total variation; two rows per entry. Used by the acceleration SLP's step LPs
    (``_accel``); the smooth stage writes ``p − n = Δx`` instead (``_stage_smooth``).
    """
    rows, cc, vals = [], [], []
    r0 = 0
    for c, a in zip(runs, aux, strict=True):
        nxt = np.roll(c, -1)
        for sign in (1.0, -1.0):
            idx = r0 + np.arange(c.size)
            rows += [idx, idx, idx]
            cc += [a, nxt, c]
            vals += [np.ones(c.size), np.full(c.size, -sign), np.full(c.size, sign)]
            r0 += c.size
    if not r0:
        return Csr.empty(0, n_col)
    return Csr.from_coo(np.concatenate(rows), np.concatenate(cc), np.concatenate(vals),
                        (r0, n_col))


#: Seed of the fixed generic tie-break cost (any fixed value; it must never change between runs).
TIE_BREAK_SEED = 20_261_216


def prefetch_tie_cost() -> None:
    """Import ``numpy.random`` (what :func:`tie_cost` draws from) in a background thread.

    Called just before a first stage whose lineage ends in the tie-break: the import (~6 ms
    of a process's start, docs/performance.md) then runs while HiGHS solves the first stage,
    which releases the GIL; :func:`tie_cost` later finds the module loaded (or waits on the
    import lock for the rest). Nothing but timing depends on it.
    """
    if "numpy.random" not in sys.modules:
        threading.Thread(target=importlib.import_module, args=("numpy.random",),
                         name="persimon-prefetch", daemon=True).start()


def tie_cost(layout: Layout, n_col: int) -> FloatArray:
    """The rate cost (faster laps first) plus a fixed generic part on the shape columns.

    ``rate / rate_scale + 0.1 Σ_j (1 + u_j) x_j / (scale_j n)``, ``u ~ U[0, 1)`` from a fixed
    seed. The costs for which an LP over a polytope has more than one optimal vertex lie on
    finitely many hyperplanes (normal to its edges); shifting a fixed vector by a continuously
    distributed one avoids them with probability one, so the minimiser is unique, and the
    fixed seed makes it the same cost every run. The rate part makes the choice sensible: of
    the profiles left, the one with the most laps per hour.
    """
    u = np.random.default_rng(TIE_BREAK_SEED).uniform(0.0, 1.0, layout.shape.size)
    cost = np.zeros(n_col)
    cost[: layout.rate.size] = layout.rate / layout.rate_scale
    cost[layout.shape] += 0.1 * (1.0 + u) / layout.shape_scale / layout.shape.size
    return cost


def keep_first(program: Program, first: StageOutcome, relative_gap: float) -> tuple[Program, float]:
    """``program`` with its own objective kept within its gap of ``first``; and the room the
    objective may lose in all (:func:`gap_of`)."""
    cost = program.lp.cost
    raw = float(cost @ first.x)
    return program.keep(raw, relative_gap * abs(raw)), gap_of(raw, relative_gap, first, cost)
