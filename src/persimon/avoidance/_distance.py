"""Exact minimum distance between two robots moving along polylines.

Between consecutive knots of both trajectories and the times either robot passes a polyline
vertex, each robot moves at constant speed along one straight segment, so the squared
distance between them is a quadratic in time; its minimum on each sub-interval is found in
closed form (vectorised over all sub-intervals).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon.avoidance._polyline import as_vertices, cumulative, point_at

__all__ = ["min_distance_exact"]

FloatArray = NDArray[np.float64]


def _vertex_times(cum: FloatArray, t: FloatArray, s: FloatArray) -> FloatArray:
    """Times at which the piecewise-linear ``s(t)`` passes a vertex of the path."""
    L = float(cum[-1])
    lo, hi = float(s[0]), float(s[-1])
    if hi <= lo:
        return np.empty(0)
    k0, k1 = int(np.floor(lo / L)), int(np.floor(hi / L))
    laps = np.arange(k0, k1 + 1, dtype=np.float64)
    marks = (laps[:, None] * L + cum[None, :-1]).ravel()
    marks = marks[(marks > lo) & (marks < hi)]
    # First time s(t) reaches each mark (stops are flat pieces; any time in a stop works
    # because both of its ends are knots already).
    i = np.searchsorted(s, marks, side="left")
    i = np.clip(i, 1, s.size - 1)
    s0, s1 = s[i - 1], s[i]
    t0, t1 = t[i - 1], t[i]
    frac = np.where(s1 > s0, (marks - s0) / np.where(s1 > s0, s1 - s0, 1.0), 0.0)
    out: FloatArray = t0 + frac * (t1 - t0)
    return out


def min_distance_exact(
    path_a: Any, traj_a: Any, path_b: Any, traj_b: Any,
    t0: float | None = None, t1: float | None = None,
) -> tuple[float, float]:
    """Minimum centre distance between two robots over ``[t0, t1]``, exactly.

    Parameters
    ----------
    path_a, path_b : ClosedPath or array_like (M, 2)
        The robots' closed polylines (metres).
    traj_a, traj_b : Trajectory or any object with ``t (K,)`` and ``s (K,)``
        Piecewise-linear unwrapped arc length ``s(t)`` (metres against seconds).
    t0, t1 : float, optional
        Time window (s); defaults to the overlap of the two trajectories.

    Returns
    -------
    distance : float
        Minimum distance between the centres (m).
    time : float
        A time (s) at which it is reached.

    Examples
    --------
    Two robots crossing the origin at right angles, one second apart, at 1 m/s: at time
    ``t`` they are at ``(t - 1, 0)`` and ``(0, t - 2)``; the distance ``√((t-1)² + (t-2)²)``
    is smallest at ``t = 1.5``: ``√0.5``.

    >>> from types import SimpleNamespace as NS
    >>> a = [[-1, 0], [5, 0], [5, -9], [-1, -9]]
    >>> b = [[0, -2], [0, 5], [-9, 5], [-9, -2]]
    >>> ta = NS(t=np.array([0.0, 3.0]), s=np.array([0.0, 3.0]))
    >>> tb = NS(t=np.array([0.0, 3.0]), s=np.array([0.0, 3.0]))
    >>> d, t = min_distance_exact(a, ta, b, tb)
    >>> round(d, 12), round(t, 12), round(0.5 ** 0.5, 12)
    (0.707106781187, 1.5, 0.707106781187)
    """
    va, vb = as_vertices(path_a), as_vertices(path_b)
    ca, cb = cumulative(va), cumulative(vb)
    ta, sa = np.asarray(traj_a.t, dtype=np.float64), np.asarray(traj_a.s, dtype=np.float64)
    tb, sb = np.asarray(traj_b.t, dtype=np.float64), np.asarray(traj_b.s, dtype=np.float64)
    lo = max(ta[0], tb[0]) if t0 is None else float(t0)
    hi = min(ta[-1], tb[-1]) if t1 is None else float(t1)
    T = np.concatenate((ta, tb, _vertex_times(ca, ta, sa), _vertex_times(cb, tb, sb),
                        [lo, hi]))
    T = np.unique(T[(lo <= T) & (hi >= T)])
    pa = point_at(va, ca, np.interp(T, ta, sa))
    pb = point_at(vb, cb, np.interp(T, tb, sb))
    D = pa - pb
    d2 = np.einsum("ij,ij->i", D, D)
    best = int(np.argmin(d2))
    dmin2, tmin = float(d2[best]), float(T[best])
    if T.size > 1:
        D0, D1 = D[:-1], D[1:]
        E = D1 - D0
        ee = np.einsum("ij,ij->i", E, E)
        u = np.where(ee > 0, -np.einsum("ij,ij->i", D0, E) / np.where(ee > 0, ee, 1.0), 0.0)
        u = np.clip(u, 0.0, 1.0)
        P = D0 + u[:, None] * E
        q = np.einsum("ij,ij->i", P, P)
        k = int(np.argmin(q))
        if q[k] < dmin2:
            dmin2 = float(q[k])
            tmin = float(T[k] + u[k] * (T[k + 1] - T[k]))
    return float(np.sqrt(max(dmin2, 0.0))), tmin
