r"""Variable lower bounds as column bounds: the shift ``y_j = z_j + l_j x_k`` (theory §4.1).

The margin LP is homogenised (Charnes–Cooper): its columns are ``y = t α`` and the lap rate
``t``, and every slowness bound becomes a row, ``y_j − t/v_max ≥ 0`` and ``y_j − t/v_min ≤ 0``.
A row ``y_j − l x_k ≥ 0`` (``l > 0``, ``x_k ≥ 0``) is a *variable lower bound*: with the change
of variables ``y_j = z_j + l x_k`` it is the column bound ``z_j ≥ 0``, and the row leaves the
model. The two models are the same LP under an affine bijection (every other row ``a·y`` reads
``a·z + (Σ_j a_j l_j) x_k``, the cost likewise, and ``y_j ≥ 0`` follows from ``z_j ≥ 0``,
``l x_k ≥ 0``), so they have the same optimal values and the same optimal faces; a solution
``z`` maps back to ``y`` exactly as the definition says. Feasibility carries over tolerance for
tolerance: the bound ``z_j ≥ −ε_p`` is the row ``y_j − l x_k ≥ −ε_p``.

What it buys is the simplex's work: the rows it drops are a third of the margin LP's (one per
basis cell), and the dual simplex no longer pivots them in and out. On the scenario of
``bench_cli_e2e.py`` (4 robots × 100 cells, ~500 point rows), docs/performance.md.

:class:`BoundShift` finds such rows in an LP (each column shifted at most once, by a column
that is not shifted itself) and translates rows, costs and solutions between the two models;
:class:`~persimon.controllers._highs.RowGeneration` applies it when asked (``shift=True``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from persimon._sparse import Csr

if TYPE_CHECKING:
    from persimon._sparse import SparseLike
    from persimon.controllers._highs import LinearProgram

__all__ = ["BoundShift"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class BoundShift:
    """``y_j = z_j + coef_j · x_{by_j}`` for the columns ``cols``; ``dropped``: their rows."""

    cols: IntArray
    by: IntArray
    coef: FloatArray
    dropped: IntArray

    @staticmethod
    def find(lp: LinearProgram) -> BoundShift | None:
        """The variable lower bound rows of ``lp`` that can become column bounds, or None.

        A row qualifies when it reads ``y_j − l x_k ≥ 0`` exactly: two entries, ``+1`` on
        ``j`` and ``−l < 0`` on ``k``, lower bound 0, no upper bound; ``y_j`` has the bounds
        ``[0, ∞)`` and ``x_k ≥ 0``. A column is shifted by its first such row. The map is one
        step (no chains): a row whose ``x_k`` is itself the ``y`` of such a row stays a row,
        and so does one whose ``y_j`` shifts another column.
        """
        A = Csr.of(lp.A)
        if A.shape[0] == 0:
            return None
        counts = np.diff(A.indptr)
        lower = np.asarray(lp.row_lower, dtype=np.float64)
        upper = np.asarray(lp.row_upper, dtype=np.float64)
        cand = np.flatnonzero((counts == 2) & (lower == 0.0) & np.isposinf(upper))
        if cand.size == 0:
            return None
        first = A.indptr[:-1][cand].astype(np.intp)
        i0, i1 = A.indices[first].astype(np.intp), A.indices[first + 1].astype(np.intp)
        v0, v1 = A.data[first], A.data[first + 1]
        # Which entry is the +1 (y_j) and which the −l (x_k); either order in the row.
        j = np.where(v0 == 1.0, i0, i1)
        k = np.where(v0 == 1.0, i1, i0)
        a_k = np.where(v0 == 1.0, v1, v0)
        a_j = np.where(v0 == 1.0, v0, v1)
        col_lo = np.asarray(lp.col_lower, dtype=np.float64)
        col_hi = np.asarray(lp.col_upper, dtype=np.float64)
        ok = (a_j == 1.0) & (a_k < 0.0) & np.isfinite(a_k) & (j != k)
        ok &= (col_lo[j] == 0.0) & np.isposinf(col_hi[j]) & (col_lo[k] >= 0.0)
        cand, j, k, coef = cand[ok], j[ok], k[ok], -a_k[ok]
        if cand.size == 0:
            return None
        # The first row per column j (rows are in order; a stable sort keeps it per column).
        by_col = np.argsort(j, kind="stable")
        first_of_col = np.ones(by_col.size, dtype=bool)
        first_of_col[1:] = j[by_col[1:]] != j[by_col[:-1]]
        pick = by_col[first_of_col]
        cand, j, k, coef = cand[pick], j[pick], k[pick], coef[pick]
        # No chains: a column that shifts another stays as it is.
        keep = ~np.isin(k, j)
        keep &= ~np.isin(j, k[keep])
        if not keep.any():
            return None
        order = np.argsort(cand[keep], kind="stable")
        return BoundShift(j[keep][order], k[keep][order], coef[keep][order], cand[keep][order])

    def rows(self, A: Csr | SparseLike) -> Csr:
        """``A`` over ``y`` as rows over ``z``: ``a·y = a·z + Σ_j a_j coef_j x_{by_j}``."""
        A = Csr.of(A)
        if A.nnz == 0:
            return A
        where = np.full(A.shape[1], -1, dtype=np.intp)
        where[self.cols] = np.arange(self.cols.size)
        pos = where[A.indices]
        hit = np.flatnonzero(pos >= 0)
        if hit.size == 0:
            return A
        rid = A.row_ids()
        s = pos[hit]
        return Csr.from_coo(
            np.concatenate((rid, rid[hit])),
            np.concatenate((A.indices, self.by[s])),
            np.concatenate((A.data, A.data[hit] * self.coef[s])),
            A.shape,
        ).eliminate_zeros()

    def cost(self, c: FloatArray) -> FloatArray:
        """The cost over ``z``: ``c·y = c_z·z``."""
        out = np.array(c, dtype=np.float64)
        np.add.at(out, self.by, out[self.cols] * self.coef)
        return out

    def solution(self, z: FloatArray) -> FloatArray:
        """``y`` from a solution ``z`` of the shifted model."""
        y = np.array(z, dtype=np.float64)
        y[self.cols] += self.coef * y[self.by]
        return y

    def model(self, lp: LinearProgram) -> tuple[Csr, FloatArray, FloatArray, FloatArray]:
        """The shifted model's ``(A, row_lower, row_upper, cost)`` (column bounds unchanged:
        ``z_j`` keeps ``[0, ∞)``, now the dropped rows' bound)."""
        A = Csr.of(lp.A)
        keep = np.ones(A.shape[0], dtype=bool)
        keep[self.dropped] = False
        rest = np.flatnonzero(keep)
        return (self.rows(A.take_rows(rest)), np.asarray(lp.row_lower)[rest],
                np.asarray(lp.row_upper)[rest], self.cost(lp.cost))
