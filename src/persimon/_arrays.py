"""Read-only array copies: how every frozen value object stores its arrays (style rule 3)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

__all__ = ["frozen", "frozen_or_none"]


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
