"""Projection of recorded poses onto a closed path as unwrapped arc length."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.errors import InputError

__all__ = ["project_onto_path"]

FloatArray = NDArray[np.float64]


def project_onto_path(
    path: Any, xy: ArrayLike, *, max_jump: float | None = None, monotone: bool = True
) -> FloatArray:
    """Project recorded positions onto a closed path as unwrapped arc length (m).

    Each pose goes to the nearest point of the polyline among those within ``max_jump``
    metres of arc length (either way) from the previous pose's position, so a pose near a
    self-crossing stays on the branch the robot was on; the first pose takes the globally
    nearest point. Arc length is unwrapped across laps.

    Parameters
    ----------
    path : ClosedPath
        Needs ``vertices (M, 2)``, ``cumulative (M + 1,)`` and ``length``.
    xy : array_like, shape (K, 2)
        Recorded positions in metres, in time order.
    max_jump : float, optional
        Largest arc-length change between consecutive poses (default ``length / 4``).
    monotone : bool
        Replace small backward steps (noise) by the running maximum so the result is a
        valid :class:`Trajectory` ``s``.

    Returns
    -------
    ndarray, shape (K,)
        Unwrapped arc length in metres; the first value lies in ``[0, length)``.
    """
    P = np.asarray(xy, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 1:
        msg = f"poses must be an (K, 2) array of x, y in metres (got shape {P.shape})"
        raise InputError(msg)
    V = np.asarray(path.vertices, dtype=np.float64)
    cum = np.asarray(path.cumulative, dtype=np.float64)
    L = float(path.length)
    A = V
    B = np.roll(V, -1, axis=0)
    AB = B - A
    seg_len2 = np.einsum("ij,ij->i", AB, AB)
    jump = L / 4 if max_jump is None else float(max_jump)
    out = np.empty(P.shape[0])
    prev_w: float | None = None
    prev_u = 0.0
    for k in range(P.shape[0]):
        AP = P[k] - A
        dot = np.einsum("ij,ij->i", AP, AB)
        u = np.clip(
            np.divide(dot, seg_len2, out=np.zeros_like(seg_len2), where=seg_len2 > 0), 0.0, 1.0
        )
        foot = A + u[:, None] * AB
        d2 = np.sum((P[k] - foot) ** 2, axis=1)
        sw = np.mod(cum[:-1] + u * np.sqrt(seg_len2), L)
        if prev_w is None:
            j = int(np.argmin(d2))
            out[k] = sw[j]
            prev_w, prev_u = float(sw[j]), float(sw[j])
            continue
        delta = np.mod(sw - prev_w + L / 2, L) - L / 2
        ok = np.abs(delta) <= jump
        cand = np.where(ok, d2, np.inf) if np.any(ok) else d2
        j = int(np.argmin(cand))
        prev_u = prev_u + float(delta[j])
        prev_w = float(sw[j])
        out[k] = prev_u
    if monotone:
        out = np.maximum.accumulate(out)
    return out
