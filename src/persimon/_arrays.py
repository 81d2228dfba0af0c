"""Read-only array copies (how every frozen value object stores its arrays, style rule 3), and
:func:`unique`."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

__all__ = ["distinct_rows", "frozen", "frozen_or_none", "unique"]


def frozen(a: ArrayLike, dtype: DTypeLike = np.float64) -> NDArray[Any]:
    """A copy of ``a`` as a ``dtype`` array that cannot be written to.

    Examples
    --------
    >>> x = frozen([1, 2])
    >>> x.dtype, x.flags.writeable
    (dtype('float64'), False)
    """
    out: NDArray[Any] = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def frozen_or_none(a: ArrayLike | None, dtype: DTypeLike = np.float64) -> NDArray[Any] | None:
    """:func:`frozen`, passing ``None`` through (optional array fields)."""
    return None if a is None else frozen(a, dtype)


def unique(a: ArrayLike) -> NDArray[Any]:
    """The sorted distinct values of ``a`` (flattened): ``np.unique(a)``, by sorting.

    ``np.unique`` (numpy 2) asks ``np.ma.is_masked`` before its hash table, which imports
    ``numpy.ma`` the first time (~8 ms of a process's start, docs/performance.md). NaNs
    collapse to one, as with ``np.unique``'s default ``equal_nan=True``.

    Examples
    --------
    >>> unique([3.0, 1.0, 3.0, float("nan"), float("nan")])
    array([ 1.,  3., nan])
    """
    v = np.sort(np.ravel(np.asarray(a)))
    if v.size < 2:
        return v
    keep = np.empty(v.size, dtype=bool)
    keep[0] = True
    np.not_equal(v[1:], v[:-1], out=keep[1:])
    if v.dtype.kind == "f" and np.isnan(v[-1]):
        keep[int(np.searchsorted(v, v[-1])) + 1 :] = False  # NaNs sort last: keep the first
    return v[keep]


def distinct_rows(a: ArrayLike) -> int:
    """How many distinct rows the 2-D array ``a`` has: ``np.unique(a, axis=0).shape[0]``
    (without numpy.ma, :func:`unique`), for finite values.

    Examples
    --------
    >>> distinct_rows([[0.0, 1.0], [2.0, 0.0], [0.0, 1.0]])
    2
    """
    v = np.asarray(a)
    if v.shape[0] < 2:
        return int(v.shape[0])
    s = v[np.lexsort(v.T[::-1])]
    return 1 + int(np.count_nonzero(np.any(s[1:] != s[:-1], axis=1)))
