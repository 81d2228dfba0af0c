"""The seam to HiGHS: model passing, options, status mapping (used by both LPs)."""

from __future__ import annotations

import contextlib
import contextvars
import enum
import os
import sys
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from persimon._arrays import unique
from persimon._sparse import Csr, hstack, vstack

if TYPE_CHECKING:
    # Imported where a model is built: commands that only read solution files (simulate,
    # plot, agent) need not load the solver (issue 14, start-up).
    import highspy

    from persimon._sparse import SparseLike

__all__ = [
    "LinearProgram",
    "RowGeneration",
    "RowGenerationResult",
    "SolverTolerances",
    "Status",
    "add_rows",
    "first_rows",
    "highs_options",
    "new_highs",
    "pass_lp",
    "solve_with_rows",
    "status_of",
]

FloatArray = NDArray[np.float64]
INF = float("inf")  # highspy.kHighsInf
#: HiGHS's ``simplex_strategy`` values.
DUAL, PRIMAL = 1, 4
#: HiGHS's ``simplex_dual_edge_weight_strategy`` value for Devex pricing (its default, -1,
#: chooses dual steepest edge).
DEVEX = 1


class Status(enum.Enum):
    """Outcome of a solve, carried on the result (an exception only at the CLI edge)."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    LIMIT = "limit"
    ERROR = "error"


#: HiGHS options set on every new instance (after persimon's own); see :func:`highs_options`.
_Option = tuple[str, bool | float | str]
_overrides: contextvars.ContextVar[tuple[_Option, ...]] = contextvars.ContextVar(
    "persimon_highs_options", default=()
)


@contextlib.contextmanager
def highs_options(**options: bool | float | str) -> Iterator[None]:
    """Set HiGHS options (e.g. ``threads=2, presolve="off"``) for the solves in this block.

    Used by the reproducibility tests: the answer must not depend on them. HiGHS fixes its
    thread pool when it first runs, so a ``threads`` change resets the global scheduler on
    entry and exit.
    """
    import highspy

    token = _overrides.set((*_overrides.get(), *options.items()))
    if "threads" in options:
        highspy.Highs.resetGlobalScheduler(True)
    try:
        yield
    finally:
        _overrides.reset(token)
        if "threads" in options:
            highspy.Highs.resetGlobalScheduler(True)


@dataclass(frozen=True)
class SolverTolerances:
    """The feasibility tolerances a HiGHS answer holds to (unscaled model, absolute).

    ``primal`` bounds the violation of every row and column bound, ``dual`` every reduced
    cost's wrong-sign part. Each is the option value HiGHS ran with, or the infeasibility it
    reported if that was larger (HiGHS may stop "optimal" slightly above its tolerance after
    unscaling). ``columns`` is the number of structural columns (the most non-basic
    variables a vertex has).
    """

    primal: float
    dual: float
    columns: int

    @staticmethod
    def of(h: highspy.Highs, columns: int) -> SolverTolerances:
        info = h.getInfo()
        eps_p = float(h.getOptionValue("primal_feasibility_tolerance")[1])
        eps_d = float(h.getOptionValue("dual_feasibility_tolerance")[1])
        got_p = float(info.max_primal_infeasibility)
        got_d = float(info.max_dual_infeasibility)
        return SolverTolerances(
            max(eps_p, got_p if np.isfinite(got_p) else 0.0),
            max(eps_d, got_d if np.isfinite(got_d) else 0.0),
            columns,
        )

    def worst(self, other: SolverTolerances) -> SolverTolerances:
        """The looser of two (an answer that went through several solves)."""
        return SolverTolerances(
            max(self.primal, other.primal),
            max(self.dual, other.dual),
            max(self.columns, other.columns),
        )


_EDGE_WEIGHTS = "simplex_dual_edge_weight_strategy"

_banner_lock = threading.Lock()
_banner_done = False


def new_highs(*, overrides: bool = True) -> highspy.Highs:
    """A silent ``Highs`` instance set to dual simplex.

    ``overrides=False`` ignores the options of :func:`highs_options` except ``threads`` (HiGHS
    fixes its global scheduler's thread count per process): for solves whose answer must be
    a deterministic function of their data (the acceleration SLP's step LPs, controllers/_accel).

    HiGHS prints a copyright banner on stdout when the first instance of a process is built,
    before any option can be set; the file descriptor is redirected for that one construction
    so CLI output (and JSON on stdout) stays clean.
    """
    import highspy

    global _banner_done
    with _banner_lock:
        if not _banner_done:
            sys.stdout.flush()
            saved = os.dup(1)
            devnull = os.open(os.devnull, os.O_WRONLY)
            try:
                os.dup2(devnull, 1)
                h = highspy.Highs()  # type: ignore[no-untyped-call]
            finally:
                os.dup2(saved, 1)
                os.close(saved)
                os.close(devnull)
            _banner_done = True
        else:
            h = highspy.Highs()  # type: ignore[no-untyped-call]
    h.setOptionValue("output_flag", False)
    h.setOptionValue("solver", "simplex")
    h.setOptionValue("simplex_strategy", DUAL)  # warm-starts after added rows
    h.setOptionValue("threads", 1)
    for key, value in _overrides.get():
        if overrides or key == "threads":
            h.setOptionValue(key, value)
    return h


@dataclass(frozen=True, eq=False)
class LinearProgram:
    """``min cost·x`` s.t. ``row_lower <= A x <= row_upper``, ``col_lower <= x <= col_upper``.

    ``A``: a :class:`~persimon._sparse.Csr` or any scipy.sparse matrix (the other objectives
    build theirs with scipy).
    """

    cost: FloatArray
    col_lower: FloatArray
    col_upper: FloatArray
    A: Csr | SparseLike
    row_lower: FloatArray
    row_upper: FloatArray


def _inf(a: FloatArray) -> FloatArray:
    return np.clip(np.asarray(a, dtype=np.float64), -INF, INF)


def pass_lp(h: highspy.Highs, lp: LinearProgram) -> None:
    """Hand the model to HiGHS as one column-wise sparse matrix."""
    import highspy

    model = highspy.HighsLp()
    A = Csr.of(lp.A)
    start, index, value = A.csc()
    model.num_col_ = int(lp.cost.size)
    model.num_row_ = int(A.shape[0])
    model.col_cost_ = np.asarray(lp.cost, dtype=np.float64)
    model.col_lower_ = _inf(lp.col_lower)
    model.col_upper_ = _inf(lp.col_upper)
    model.row_lower_ = _inf(lp.row_lower)
    model.row_upper_ = _inf(lp.row_upper)
    model.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    model.a_matrix_.start_ = start
    model.a_matrix_.index_ = index
    model.a_matrix_.value_ = value
    h.passModel(model)


def add_rows(
    h: highspy.Highs, A: Csr | SparseLike, lower: FloatArray, upper: FloatArray
) -> None:
    """Append rows (the basis is kept, so dual simplex warm-starts)."""
    A = Csr.of(A)
    h.addRows(
        int(A.shape[0]),
        _inf(lower),
        _inf(upper),
        int(A.nnz),
        A.indptr[:-1].astype(np.int32),
        A.indices.astype(np.int32),
        A.data.astype(np.float64),
    )


def _status_map() -> dict[object, Status]:
    import highspy

    return {
        highspy.HighsModelStatus.kOptimal: Status.OPTIMAL,
        highspy.HighsModelStatus.kInfeasible: Status.INFEASIBLE,
        highspy.HighsModelStatus.kUnbounded: Status.UNBOUNDED,
        highspy.HighsModelStatus.kUnboundedOrInfeasible: Status.UNBOUNDED,
        highspy.HighsModelStatus.kTimeLimit: Status.LIMIT,
        highspy.HighsModelStatus.kIterationLimit: Status.LIMIT,
        highspy.HighsModelStatus.kSolutionLimit: Status.LIMIT,
        highspy.HighsModelStatus.kMemoryLimit: Status.LIMIT,
    }


def status_of(h: highspy.Highs) -> tuple[Status, str]:
    """Map ``HighsModelStatus`` to :class:`Status` and HiGHS's own wording."""
    st = h.getModelStatus()
    return _status_map().get(st, Status.ERROR), str(h.modelStatusToString(st))


@dataclass(frozen=True, eq=False)
class RowGenerationResult:
    """Outcome of :func:`solve_with_rows`."""

    status: Status
    message: str
    x: FloatArray
    rows_used: int
    rounds: int
    iterations: int
    tolerances: SolverTolerances
    #: Candidate rows outside the active set are violated by at most this (0: all rows in).
    row_tolerance: float
    #: The candidate rows in the final LP.
    active: NDArray[np.intp]


RowBlock = tuple["Csr | SparseLike", FloatArray, FloatArray]


def first_rows(score: FloatArray, count: int) -> NDArray[np.intp]:
    """Row generation's first rows: the ``count // 2`` lowest ``score`` (the worst rows at a
    reference answer, e.g. every cell at ``v_max``) and ``count // 2`` spread evenly over
    all candidates, sorted and distinct."""
    half = count // 2
    worst = np.argpartition(score, half)[:half]
    stride = np.linspace(0, score.size - 1, half).astype(np.intp)
    return unique(np.concatenate((worst, stride)))


class RowGeneration:
    """One HiGHS instance solving an LP plus candidate rows, re-solved after appends.

    ``rows(idx)`` returns the candidate rows ``idx`` as ``(A, lower, upper)`` over the
    columns the LP had when the session began (later columns are padded with zeros);
    ``violation(x)`` returns how much every candidate row is violated at ``x`` (<= 0:
    holds). With ``initial`` None every candidate is added up front. Otherwise start from
    ``initial``, then repeatedly add the most violated rows (``batch`` or half the active
    set, whichever is larger) and re-solve — HiGHS keeps the basis across ``addRows``, so
    the dual simplex warm-starts — until no row is violated by more than ``tolerance``.
    :meth:`append` adds columns, fixed rows and a new cost and keeps the basis, so a later
    stage starts from the previous stage's optimal basis.

    ``devex``: price the dual simplex with Devex weights instead of HiGHS's default dual
    steepest edge. Every ``addRows``/``addCols`` and every new cost discards the steepest-edge
    weights, and HiGHS recomputes them from scratch (one BTRAN per row) before its next
    iteration; a lineage re-solved after each round and each stage pays that every time,
    while Devex weights restart at 1 for free. On the scenario of ``bench_cli_e2e.py`` the
    three stages take 48 against 75 ms of HiGHS, 1.1-1.8x less from 2,000 to 100,000 points
    (docs/performance.md). Only for programs whose answer is unique (the stage lineages,
    which end in the tie-break): the pricing rule changes the path, so on a degenerate LP
    it may change the vertex returned. A ``simplex_dual_edge_weight_strategy`` set through
    :func:`highs_options` is kept.

    ``shift``: hand HiGHS the model with its variable lower bound rows ``y_j − l x_k ≥ 0`` as
    column bounds (:class:`~persimon.controllers._shift.BoundShift`, the same LP under a change
    of variables); rows, costs and answers go through the map, so callers see the model they
    built. On the stage lineages: 43 against 33 ms of HiGHS on ``bench_cli_e2e.py``.
    """

    def __init__(
        self,
        fixed: LinearProgram,
        n_candidates: int,
        rows: Callable[[NDArray[np.intp]], RowBlock],
        violation: Callable[[FloatArray], FloatArray],
        initial: NDArray[np.intp] | None,
        *,
        tolerance: float,
        batch: int,
        max_rounds: int = 200,
        devex: bool = False,
        shift: bool = False,
    ) -> None:
        from persimon.controllers._shift import BoundShift

        self.rows, self.violation = rows, violation
        self.generate = initial is not None
        self.tolerance, self.batch, self.max_rounds = tolerance, batch, max_rounds
        active = np.arange(n_candidates) if initial is None else unique(initial)
        self.in_active = np.zeros(n_candidates, dtype=bool)
        self.in_active[active] = True
        self.n_base = int(fixed.cost.size)
        self.n_col = self.n_base
        self.cost = np.asarray(fixed.cost, dtype=np.float64)
        A0, lo0, hi0 = rows(active)
        self.h = new_highs()
        if devex and not any(k == _EDGE_WEIGHTS for k, _ in _overrides.get()):
            self.h.setOptionValue(_EDGE_WEIGHTS, DEVEX)
        self.shift = BoundShift.find(fixed) if shift else None
        if self.shift is None:
            A_fix, lo_fix, hi_fix = Csr.of(fixed.A), fixed.row_lower, fixed.row_upper
            cost0 = fixed.cost
        else:
            A_fix, lo_fix, hi_fix, cost0 = self.shift.model(fixed)
            A0 = self.shift.rows(A0)
        pass_lp(
            self.h,
            LinearProgram(
                cost0,
                fixed.col_lower,
                fixed.col_upper,
                vstack([A_fix, Csr.of(A0)]),
                np.concatenate((lo_fix, lo0)),
                np.concatenate((hi_fix, hi0)),
            ),
        )

    def _pad(self, A: Csr | SparseLike) -> Csr:
        A = Csr.of(A)
        if self.n_col == self.n_base:
            return A
        return hstack([A, Csr.empty(A.shape[0], self.n_col - self.n_base)])

    def append(
        self,
        col_lower: FloatArray,
        col_upper: FloatArray,
        A: Csr | SparseLike | None,
        row_lower: FloatArray,
        row_upper: FloatArray,
        cost: FloatArray,
    ) -> None:
        """Add columns (zero in every existing row), fixed rows over all columns, a new cost."""
        k = int(np.size(col_lower))
        if k:
            self.h.addCols(
                k,
                np.zeros(k),
                _inf(col_lower),
                _inf(col_upper),
                0,
                np.zeros(k, dtype=np.int32),
                np.zeros(0, dtype=np.int32),
                np.zeros(0),
            )
            self.n_col += k
        if A is not None and A.shape[0]:
            add_rows(self.h, A if self.shift is None else self.shift.rows(A), row_lower,
                     row_upper)
        self.cost = np.asarray(cost, dtype=np.float64)
        model_cost = self.cost if self.shift is None else self.shift.cost(self.cost)
        self.h.changeColsCost(self.n_col, np.arange(self.n_col, dtype=np.int32), model_cost)

    def exchange(self, rows: NDArray[np.intp], cols: NDArray[np.intp]) -> bool:
        """Basis exchange before a run: model rows ``rows`` leave the basis, columns ``cols`` enter.

        For rows just appended (HiGHS adds them basic) that are equalities, each paired with a
        column just added (nonbasic at its bound 0) that appears in no other row but its own:
        the basis stays nonsingular (block triangular, one such entry per new row) and its
        basic solution keeps every other value. Anything else (an invalid basis, a row not
        basic, a column basic already) leaves the basis as HiGHS extended it: returns False.
        """
        import highspy

        basis = self.h.getBasis()
        if not basis.valid or rows.size != cols.size:
            return False
        basic, lower = highspy.HighsBasisStatus.kBasic, highspy.HighsBasisStatus.kLower
        col_status, row_status = list(basis.col_status), list(basis.row_status)
        if any(row_status[i] != basic for i in rows) or any(col_status[j] == basic for j in cols):
            return False
        for i in rows.tolist():
            row_status[i] = lower
        for j in cols.tolist():
            col_status[j] = basic
        basis.col_status, basis.row_status = col_status, row_status
        return self.h.setBasis(basis) == highspy.HighsStatus.kOk

    def run(self, *, primal_first: bool = False) -> RowGenerationResult:
        """Solve (with row generation) from the current basis.

        ``primal_first``: the current basis is primal feasible for the model as it stands
        (only the cost changed, and rows were added that hold at the last answer), so the
        first solve runs the primal simplex, which starts from it in phase 2; the dual simplex
        would first have to repair the dual feasibility the new cost broke (on the benchmark
        of ``bench_cli_e2e.py``, the tie-break: 219 iterations against 1,158). Rows added by
        row generation are violated at the answer, so later rounds go back to the dual simplex.
        A ``simplex_strategy`` set through :func:`highs_options` is kept throughout.
        """
        h = self.h
        rounds = iterations = 0
        x = np.zeros(self.n_col)
        switch = primal_first and not any(k == "simplex_strategy" for k, _ in _overrides.get())
        while True:
            if switch:
                h.setOptionValue("simplex_strategy", PRIMAL if rounds == 0 else DUAL)
            h.run()
            rounds += 1
            info = h.getInfo()
            iterations += int(info.simplex_iteration_count)
            status, text = status_of(h)
            if status is not Status.OPTIMAL:
                break
            x = np.asarray(h.getSolution().col_value, dtype=np.float64)
            if self.shift is not None:
                x = self.shift.solution(x)
            if not self.generate:
                break
            v = self.violation(x[: self.n_base])
            new = np.flatnonzero((v > self.tolerance) & ~self.in_active)
            if new.size == 0:
                break
            if rounds >= self.max_rounds:
                status, text = Status.LIMIT, f"row generation stopped after {rounds} rounds"
                break
            k = max(self.batch, int(self.in_active.sum()) // 2)
            if new.size > k:
                new = new[np.argpartition(-v[new], k)[:k]]
            self.in_active[new] = True
            A, lo, hi = self.rows(new)
            if self.shift is not None:
                A = self.shift.rows(A)
            add_rows(h, self._pad(A), lo, hi)
        return RowGenerationResult(
            status,
            text,
            x,
            int(self.in_active.sum()),
            rounds,
            iterations,
            SolverTolerances.of(h, self.n_col),
            self.tolerance if self.generate else 0.0,
            np.flatnonzero(self.in_active),
        )


def solve_with_rows(
    fixed: LinearProgram,
    n_candidates: int,
    rows: Callable[[NDArray[np.intp]], RowBlock],
    violation: Callable[[FloatArray], FloatArray],
    initial: NDArray[np.intp] | None,
    *,
    tolerance: float,
    batch: int,
    max_rounds: int = 200,
) -> RowGenerationResult:
    """Solve ``fixed`` plus candidate rows, all at once or by row generation (one
    :class:`RowGeneration` run)."""
    return RowGeneration(
        fixed,
        n_candidates,
        rows,
        violation,
        initial,
        tolerance=tolerance,
        batch=batch,
        max_rounds=max_rounds,
    ).run()
