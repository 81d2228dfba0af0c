"""The seam to HiGHS: model passing, options, status mapping (used by both LPs)."""

from __future__ import annotations

import enum
import os
import sys
import threading
from dataclasses import dataclass

import highspy
import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

__all__ = ["LinearProgram", "Status", "add_rows", "new_highs", "pass_lp", "status_of"]

FloatArray = NDArray[np.float64]
INF = float(highspy.kHighsInf)


class Status(enum.Enum):
    """Outcome of a solve, carried on the result (an exception only at the CLI edge)."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    LIMIT = "limit"
    ERROR = "error"


_banner_lock = threading.Lock()
_banner_done = False


def new_highs() -> highspy.Highs:
    """A silent ``Highs`` instance set to dual simplex.

    HiGHS prints a copyright banner on stdout when the first instance of a process is built,
    before any option can be set; the file descriptor is redirected for that one construction
    so CLI output (and JSON on stdout) stays clean.
    """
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
    h.setOptionValue("simplex_strategy", 1)  # dual simplex: warm-starts after added rows
    h.setOptionValue("threads", 1)
    return h


@dataclass(frozen=True, eq=False)
class LinearProgram:
    """``min cost·x`` s.t. ``row_lower <= A x <= row_upper``, ``col_lower <= x <= col_upper``."""

    cost: FloatArray
    col_lower: FloatArray
    col_upper: FloatArray
    A: sps.csr_array
    row_lower: FloatArray
    row_upper: FloatArray


def _inf(a: FloatArray) -> FloatArray:
    return np.clip(np.asarray(a, dtype=np.float64), -INF, INF)


def pass_lp(h: highspy.Highs, lp: LinearProgram) -> None:
    """Hand the model to HiGHS as one column-wise sparse matrix."""
    model = highspy.HighsLp()
    A = sps.csc_array(lp.A)
    model.num_col_ = int(lp.cost.size)
    model.num_row_ = int(A.shape[0])
    model.col_cost_ = np.asarray(lp.cost, dtype=np.float64)
    model.col_lower_ = _inf(lp.col_lower)
    model.col_upper_ = _inf(lp.col_upper)
    model.row_lower_ = _inf(lp.row_lower)
    model.row_upper_ = _inf(lp.row_upper)
    model.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    model.a_matrix_.start_ = A.indptr.astype(np.int32)
    model.a_matrix_.index_ = A.indices.astype(np.int32)
    model.a_matrix_.value_ = A.data.astype(np.float64)
    h.passModel(model)


def add_rows(h: highspy.Highs, A: sps.csr_array, lower: FloatArray, upper: FloatArray) -> None:
    """Append rows (the basis is kept, so dual simplex warm-starts)."""
    A = sps.csr_array(A)
    h.addRows(
        int(A.shape[0]),
        _inf(lower),
        _inf(upper),
        int(A.nnz),
        A.indptr[:-1].astype(np.int32),
        A.indices.astype(np.int32),
        A.data.astype(np.float64),
    )


_STATUS = {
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
    return _STATUS.get(st, Status.ERROR), str(h.modelStatusToString(st))
