"""Exact minimum distance between two robots moving along polylines.

Between consecutive knots of both trajectories and the times either robot passes a polyline
vertex, each robot moves with constant acceleration along one straight segment, so the
difference of their positions is ``D(τ) = D0 + B τ + C τ²`` and the squared distance a
quartic in time; its minimum on each sub-interval is at an end or at a real root of the
cubic ``D·D' = 0`` (closed form where ``C = 0``, constant speeds; otherwise the eigenvalues of
the companion matrices, vectorised over all sub-intervals).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from persimon._arrays import unique
from persimon.avoidance._polyline import as_vertices, cumulative, point_at

__all__ = ["min_distance_exact"]

FloatArray = NDArray[np.float64]


def _motion(traj: Any) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``t, s, v, a`` of a trajectory; without ``v``/``a``, piecewise-linear ``s(t)``."""
    t = np.asarray(traj.t, dtype=np.float64)
    s = np.asarray(traj.s, dtype=np.float64)
    v, a = getattr(traj, "v", None), getattr(traj, "a", None)
    if v is None or a is None:
        vv = np.diff(s) / np.diff(t)
        return t, s, np.append(vv, vv[-1]), np.zeros_like(t)
    return t, s, np.asarray(v, dtype=np.float64), np.asarray(a, dtype=np.float64)


def _state(t: FloatArray, s: FloatArray, v: FloatArray, a: FloatArray, when: FloatArray
           ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Arc length, speed and acceleration just after each time in ``when``."""
    k = np.clip(np.searchsorted(t, when, side="right") - 1, 0, t.size - 2)
    tau = when - t[k]
    pos = np.clip(s[k] + tau * (v[k] + 0.5 * a[k] * tau), s[k], s[k + 1])
    return pos, np.maximum(v[k] + a[k] * tau, 0.0), a[k]


def _vertex_times(cum: FloatArray, t: FloatArray, s: FloatArray, v: FloatArray,
                  a: FloatArray) -> FloatArray:
    """Times at which the motion ``s(t)`` first passes a vertex of the path."""
    from persimon.motion._pieces import time_to_cover

    L = float(cum[-1])
    lo, hi = float(s[0]), float(s[-1])
    if hi <= lo:
        return np.empty(0)
    k0, k1 = int(np.floor(lo / L)), int(np.floor(hi / L))
    laps = np.arange(k0, k1 + 1, dtype=np.float64)
    marks = (laps[:, None] * L + cum[None, :-1]).ravel()
    marks = marks[(marks > lo) & (marks < hi)]
    # First time s(t) reaches each mark (stops are flat pieces; any time in a stop works
    # because both of its ends are knots already): the exact inverse of the piece.
    i = np.clip(np.searchsorted(s, marks, side="left"), 1, s.size - 1) - 1
    tau = time_to_cover(marks - s[i], v[i], a[i])
    out: FloatArray = t[i] + np.clip(tau, 0.0, t[i + 1] - t[i])
    return out


def _directions(verts: FloatArray, cum: FloatArray, s_mid: FloatArray) -> FloatArray:
    """Unit direction (n, 2) of the polyline segment at arc lengths ``s_mid``."""
    L = float(cum[-1])
    seg = np.clip(np.searchsorted(cum, np.mod(s_mid, L), side="right") - 1, 0, cum.size - 2)
    d = np.roll(verts, -1, axis=0)[seg] - verts[seg]
    n = np.hypot(d[:, 0], d[:, 1])
    out: FloatArray = d / np.where(n > 0, n, 1.0)[:, None]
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
        Unwrapped arc length ``s(t)`` (metres against seconds); with ``v`` and ``a`` (the
        :class:`~persimon.motion.Trajectory` contract) constant-acceleration pieces,
        without them piecewise linear.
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
    A, B_ = _motion(traj_a), _motion(traj_b)
    lo = max(A[0][0], B_[0][0]) if t0 is None else float(t0)
    hi = min(A[0][-1], B_[0][-1]) if t1 is None else float(t1)
    T = np.concatenate((A[0], B_[0], _vertex_times(ca, *A), _vertex_times(cb, *B_), [lo, hi]))
    T = unique(T[(lo <= T) & (hi >= T)])
    sa, spa, aa = _state(*A, T)
    sb, spb, ab = _state(*B_, T)
    pa = point_at(va, ca, sa)
    pb = point_at(vb, cb, sb)
    D = pa - pb
    d2 = np.einsum("ij,ij->i", D, D)
    best = int(np.argmin(d2))
    dmin2, tmin = float(d2[best]), float(T[best])
    if T.size > 1:
        h = np.diff(T)
        # On each sub-interval both robots stay on one segment and one piece of motion.
        mid = T[:-1] + 0.5 * h
        ea = _directions(va, ca, _state(*A, mid)[0])
        eb = _directions(vb, cb, _state(*B_, mid)[0])
        D0 = D[:-1]
        Bv = ea * spa[:-1, None] - eb * spb[:-1, None]
        Cv = 0.5 * (ea * aa[:-1, None] - eb * ab[:-1, None])
        # (D0 + B τ + C τ²)·(B + 2 C τ) = c3 τ³ + c2 τ² + c1 τ + c0
        c3 = 2.0 * np.einsum("ij,ij->i", Cv, Cv)
        c2 = 3.0 * np.einsum("ij,ij->i", Bv, Cv)
        c1 = np.einsum("ij,ij->i", Bv, Bv) + 2.0 * np.einsum("ij,ij->i", D0, Cv)
        c0 = np.einsum("ij,ij->i", D0, Bv)
        cand = [np.where(c1 > 0, -c0 / np.where(c1 > 0, c1, 1.0), 0.0)[:, None]]
        cubic = c3 > 1e-14 * np.maximum(1.0, np.abs(c1) + np.abs(c2))
        roots = np.zeros((h.size, 3))
        if np.any(cubic):
            idx = np.flatnonzero(cubic)
            comp = np.zeros((idx.size, 3, 3))
            comp[:, 0, :] = -np.stack((c2[idx], c1[idx], c0[idx]), axis=1) / c3[idx, None]
            comp[:, 1, 0] = comp[:, 2, 1] = 1.0
            ev = np.linalg.eigvals(comp)
            roots[idx] = np.where(np.abs(ev.imag) <= 1e-9 * (1.0 + np.abs(ev.real)),
                                  ev.real, 0.0)
            cand[0][idx, 0] = 0.0
        tau = np.clip(np.concatenate([*cand, roots], axis=1), 0.0, h[:, None])
        P = (D0[:, None, :] + Bv[:, None, :] * tau[:, :, None]
             + Cv[:, None, :] * (tau**2)[:, :, None])
        q = np.einsum("ijk,ijk->ij", P, P)
        k, j = np.unravel_index(int(np.argmin(q)), q.shape)
        if q[k, j] < dmin2:
            dmin2 = float(q[k, j])
            tmin = float(T[k] + tau[k, j])
    return float(np.sqrt(max(dmin2, 0.0))), tmin
