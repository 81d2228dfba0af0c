r"""Compressed sparse rows in numpy: the matrices of the default solve, without scipy.sparse.

Importing ``scipy.sparse`` costs about 0.1 s (scipy's array-API layer clones the numpy
namespace, which loads ``numpy.f2py``, ``numpy.testing``, ``numpy.ma`` …), a fifth of a whole
``persimon solve`` on 10,000 points (issue 14, ``docs/performance.md``). The LP of the margin
objective needs only a few operations on its matrices, so they are written here on plain
arrays: build from triplets, select rows, stack, scale, multiply by a dense vector, and hand
over column-wise to HiGHS. Everything else in persimon may still use scipy.sparse (imported
where it is used); :meth:`Csr.of` takes either, :meth:`Csr.to_scipy` gives one back.

A :class:`Csr` is canonical: column indices sorted within each row, no duplicates (explicit
zeros may stay, as in scipy). The arithmetic is scipy's, in the same order, so the matrices
handed to HiGHS are the same to the last bit:

* duplicates are summed in the order they were given (scipy's ``sum_duplicates`` after its
  sort; the order of three or more duplicates of one entry is unspecified there, two sum
  alike in any order);
* ``A @ x`` sums each row left to right from zero, as ``csr_matvec`` does (``np.bincount``
  accumulates in input order);
* :meth:`Csr.csc` is the stable counting sort by column of ``csr_tocsc``.

``tests/test_sparse.py`` checks every operation against scipy.sparse, bit for bit.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from typing import TypeAlias

    import scipy.sparse as sps

    #: A scipy.sparse matrix, which every function taking a :class:`Csr` also takes.
    SparseLike: TypeAlias = sps.sparray | sps.spmatrix

__all__ = ["Csr", "as_scipy", "hstack", "vstack"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


#: From this many stored entries a product ``A @ x`` goes through scipy.sparse's C loop (imported
#: then, once, about 0.13 s). numpy's gather, multiply and ``bincount`` take about 3.5 ns per
#: entry (4.4 before the gather used intp indices) against scipy's 0.7 ns (measured on this
#: machine at 540,000 entries); a solve makes some 10–25 products of its point rows, so scipy's
#: import pays for itself from about 1.5–2 million entries (90,000 points × 4 robots × 200
#: cells: 3.6 million, and 23 products took 0.6 s in numpy against 0.04 s in scipy). Both
#: give the same sums bit for bit (each row left to right from zero), so the switch changes
#: no result.
SCIPY_PRODUCT_NNZ = 1_000_000


def _sums(group: IntArray, weights: FloatArray, n: int) -> FloatArray:
    """``out[g] = Σ weights[group == g]``, added in input order from zero (``np.bincount``)."""
    out: FloatArray = np.bincount(group, weights=weights, minlength=n).astype(np.float64,
                                                                              copy=False)
    return out


def _positions(a_start: IntArray, b_start: IntArray, count: IntArray) -> IntArray:
    """Where the entries of runs laid out from ``b_start`` (consecutively, ``count`` each)
    lie in an array whose runs start at ``a_start``: each entry's run offset plus its
    position. The same map reads selected rows (:meth:`Csr.take_rows`) and places a block's
    rows among the others (:func:`hstack`)."""
    return np.repeat(a_start - b_start, count) + np.arange(int(np.sum(count)))


def _index_dtype(n: int) -> type[np.signedinteger[Any]]:
    """scipy's choice: 32-bit indices while they fit."""
    return np.int32 if n <= np.iinfo(np.int32).max else np.int64


@dataclass(frozen=True, eq=False)
class Csr:
    """A canonical CSR matrix, shape ``(n_rows, n_cols)``.

    Examples
    --------
    >>> A = Csr.from_coo([0, 0, 1, 0], [2, 0, 1, 2], [1.0, 2.0, 3.0, 4.0], (2, 3))
    >>> A.toarray().tolist()
    [[2.0, 0.0, 5.0], [0.0, 3.0, 0.0]]
    >>> (A @ np.array([1.0, 1.0, 1.0])).tolist()
    [7.0, 3.0]
    """

    data: FloatArray
    indices: NDArray[np.signedinteger[Any]]
    indptr: NDArray[np.signedinteger[Any]]
    shape: tuple[int, int]

    # -- construction -----------------------------------------------------------------

    @staticmethod
    def from_coo(
        rows: ArrayLike, cols: ArrayLike, vals: ArrayLike, shape: tuple[int, int]
    ) -> Csr:
        """From triplets (any order); duplicates summed in the order given."""
        n, m = int(shape[0]), int(shape[1])
        r = np.asarray(rows, dtype=np.int64).ravel()
        c = np.asarray(cols, dtype=np.int64).ravel()
        v = np.asarray(vals, dtype=np.float64).ravel()
        if not r.size == c.size == v.size:
            msg = f"rows, cols and vals must have one length (got {r.size}, {c.size}, {v.size})"
            raise ValueError(msg)
        if r.size and (r.min() < 0 or r.max() >= n or c.min() < 0 or c.max() >= m):
            msg = f"an index lies outside the shape {(n, m)}"
            raise ValueError(msg)
        key = r * m + c
        order = np.argsort(key, kind="stable")
        key = key[order]
        new = np.ones(key.size, dtype=bool)
        new[1:] = key[1:] != key[:-1]
        group = np.cumsum(new) - 1
        # bincount adds in input order: the sum of duplicates is left to right (from zero,
        # which changes nothing but the sign of a zero: single entries are copied as they are).
        vo = v[order]
        if new.all():
            data = vo
        else:
            data = _sums(group, vo, int(new.sum()))
            single = np.ones(data.size, dtype=bool)
            single[group[~new]] = False
            data[single] = vo[new][single]
        uniq = key[new]
        idx = _index_dtype(max(n, m, uniq.size))
        indptr = np.zeros(n + 1, dtype=idx)
        np.cumsum(np.bincount(uniq // m if m else uniq, minlength=n), out=indptr[1:])
        return Csr(data, (uniq % m if m else uniq).astype(idx), indptr, (n, m))

    @staticmethod
    def empty(n_rows: int, n_cols: int) -> Csr:
        """An all-zero matrix."""
        return Csr(np.zeros(0), np.zeros(0, dtype=np.int32),
                   np.zeros(int(n_rows) + 1, dtype=np.int32), (int(n_rows), int(n_cols)))

    @staticmethod
    def of(A: Csr | SparseLike) -> Csr:
        """``A`` as a :class:`Csr` (a scipy.sparse matrix is converted, made canonical)."""
        if isinstance(A, Csr):
            return A
        B = A.tocsr()
        if not B.has_canonical_format:  # canonical already: share its arrays, no copy
            if B is A:
                B = B.copy()
            B.sum_duplicates()
        return Csr(np.asarray(B.data, dtype=np.float64), B.indices, B.indptr,
                   (int(B.shape[0]), int(B.shape[1])))

    # -- views ------------------------------------------------------------------------

    @property
    def nnz(self) -> int:
        return int(self.indptr[-1])

    def row_ids(self) -> IntArray:
        """The row of every stored entry (computed once; do not write to it)."""
        return self._row_ids

    @functools.cached_property
    def _row_ids(self) -> IntArray:
        return np.repeat(np.arange(self.shape[0]), np.diff(self.indptr))

    @functools.cached_property
    def _gather(self) -> IntArray:
        # numpy gathers with intp indices about 3x faster than with int32 ones (converted at
        # every call): 0.09 against 0.29 ms for x[indices] at 130,000 entries, two thirds of a
        # product's time. Kept once per matrix (products of a solve reuse their matrices).
        return self.indices.astype(np.intp, copy=False)

    @functools.cached_property
    def _scipy(self) -> sps.csr_array:
        return self.to_scipy()  # shares the arrays (no copy)

    def toarray(self) -> FloatArray:
        """The dense matrix."""
        out = np.zeros(self.shape)
        out[self.row_ids(), self.indices] = self.data
        return out

    def to_scipy(self) -> sps.csr_array:
        """The same matrix as a ``scipy.sparse.csr_array`` (imports scipy.sparse)."""
        import scipy.sparse as sps

        return sps.csr_array((self.data, self.indices, self.indptr), shape=self.shape)

    # -- arithmetic -------------------------------------------------------------------

    def __matmul__(self, x: ArrayLike) -> FloatArray:
        """``A @ x`` for a dense ``x`` of shape ``(n_cols,)`` or ``(n_cols, k)``.

        Large matrices (:data:`SCIPY_PRODUCT_NNZ`) use scipy.sparse's product: the same sums.
        """
        xa = np.asarray(x, dtype=np.float64)
        if self.nnz >= SCIPY_PRODUCT_NNZ:
            out: FloatArray = np.asarray(self._scipy @ xa, dtype=np.float64)
            return out
        rid = self.row_ids()
        if xa.ndim == 1:
            return _sums(rid, self.data * xa[self._gather], self.shape[0])
        prod = self.data[:, None] * xa[self._gather]
        return np.column_stack(
            [_sums(rid, prod[:, k], self.shape[0]) for k in range(xa.shape[1])]
        ) if xa.shape[1] else np.zeros((self.shape[0], 0))

    def divided(self, divisor: float) -> Csr:
        """``A / divisor`` as scipy.sparse computes it: ``A · (1/divisor)``."""
        return Csr(self.data * (1.0 / divisor), self.indices, self.indptr, self.shape)

    def scale_rows(self, c: ArrayLike) -> Csr:
        """``diag(c) A``: one multiply per stored entry."""
        ca = np.asarray(c, dtype=np.float64)
        return Csr(self.data * np.repeat(ca, np.diff(self.indptr)), self.indices, self.indptr,
                   self.shape)

    def eliminate_zeros(self) -> Csr:
        """Without stored zeros."""
        keep = self.data != 0
        if keep.all():
            return self
        counts = np.bincount(self.row_ids()[keep], minlength=self.shape[0])
        indptr = np.zeros_like(self.indptr)
        np.cumsum(counts, out=indptr[1:])
        return Csr(self.data[keep], self.indices[keep], indptr, self.shape)

    # -- rows -------------------------------------------------------------------------

    def take_rows(self, idx: ArrayLike) -> Csr:
        """Rows ``idx`` (integers, any order, repeats allowed) in that order."""
        ia = np.asarray(idx, dtype=np.intp).ravel()
        start = self.indptr[:-1][ia].astype(np.intp)
        count = (self.indptr[1:][ia] - self.indptr[:-1][ia]).astype(np.intp)
        indptr = np.zeros(ia.size + 1, dtype=self.indptr.dtype)
        np.cumsum(count, out=indptr[1:])
        pos = _positions(start, indptr[:-1].astype(np.intp), count)
        return Csr(self.data[pos], self.indices[pos], indptr, (ia.size, self.shape[1]))

    def row_slice(self, start: int, stop: int | None = None) -> Csr:
        """Rows ``start:stop``."""
        stop = self.shape[0] if stop is None else stop
        a, b = int(self.indptr[start]), int(self.indptr[stop])
        return Csr(self.data[a:b], self.indices[a:b], self.indptr[start : stop + 1] - a,
                   (stop - start, self.shape[1]))

    # -- hand-over --------------------------------------------------------------------

    def csc(self) -> tuple[NDArray[np.int32], NDArray[np.int32], FloatArray]:
        """``(start, index, value)`` column-wise, as HiGHS takes them (int32 indices)."""
        order = np.argsort(self.indices, kind="stable")
        start = np.zeros(self.shape[1] + 1, dtype=np.int32)
        np.cumsum(np.bincount(self.indices, minlength=self.shape[1]), out=start[1:])
        return start, self.row_ids()[order].astype(np.int32), self.data[order]


def hstack(blocks: Sequence[Csr]) -> Csr:
    """``[A_1, A_2, …]`` side by side (equal row counts)."""
    n = blocks[0].shape[0]
    if any(b.shape[0] != n for b in blocks):
        msg = f"blocks must have {n} rows each (got {[b.shape[0] for b in blocks]})"
        raise ValueError(msg)
    offsets = np.cumsum([0, *(b.shape[1] for b in blocks)])
    m = int(offsets[-1])
    counts = sum(np.diff(b.indptr).astype(np.int64) for b in blocks)
    nnz = int(np.sum(counts)) if n else 0
    idx = _index_dtype(max(n, m, nnz))
    indptr = np.zeros(n + 1, dtype=idx)
    np.cumsum(counts, out=indptr[1:])
    data = np.empty(nnz)
    indices = np.empty(nnz, dtype=idx)
    done = indptr[:-1].astype(np.int64)
    for b, off in zip(blocks, offsets[:-1], strict=False):
        k = np.diff(b.indptr).astype(np.int64)
        pos = _positions(done, b.indptr[:-1].astype(np.int64), k)
        data[pos] = b.data
        indices[pos] = b.indices + off
        done = done + k
    return Csr(data, indices, indptr, (n, m))


def vstack(blocks: Sequence[Csr]) -> Csr:
    """``[A_1; A_2; …]`` one under the other (equal column counts)."""
    m = blocks[0].shape[1]
    if any(b.shape[1] != m for b in blocks):
        msg = f"blocks must have {m} columns each (got {[b.shape[1] for b in blocks]})"
        raise ValueError(msg)
    n = sum(b.shape[0] for b in blocks)
    nnz = sum(b.nnz for b in blocks)
    idx = _index_dtype(max(n, m, nnz))
    ends = np.cumsum([0, *(b.nnz for b in blocks)])
    indptr = np.concatenate(
        [np.zeros(1, dtype=idx)] + [b.indptr[1:].astype(idx) + e for b, e in
                                    zip(blocks, ends[:-1], strict=False)]
    )
    return Csr(np.concatenate([b.data for b in blocks]).astype(np.float64),
               np.concatenate([b.indices.astype(idx) for b in blocks]), indptr, (n, m))


def as_scipy(A: Csr | SparseLike) -> sps.csr_array:
    """``A`` as a ``scipy.sparse.csr_array`` (for the code that works with scipy.sparse)."""
    if isinstance(A, Csr):
        return A.to_scipy()
    import scipy.sparse as sps

    return sps.csr_array(A)
