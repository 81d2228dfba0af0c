"""Steady state without simulating: the single-robot limit cycle and the multi-robot bound."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import frozen, unique
from persimon.errors import InputError
from persimon.motion import SpeedProfile, Trajectory
from persimon.sim._events import ArcsLike, integrate

__all__ = ["SteadyState", "arc_times", "multi_robot_peak_bound", "steady_state_peak"]

FloatArray = NDArray[np.float64]

#: Largest number of breakpoints w = k T_r examined by the multi-robot bound.
_MAX_BREAKPOINTS = 2_000_000


def arc_times(arcs: ArcsLike, profile: SpeedProfile) -> tuple[FloatArray, FloatArray]:
    """Time (s, from arc length 0) at which the robot enters and leaves every arc, (K,) each."""
    a = np.asarray(arcs.start, dtype=np.float64)
    b = np.asarray(arcs.end, dtype=np.float64)
    return profile.time_to(a), profile.time_to(b)


def _tau(arcs: ArcsLike, profile: SpeedProfile) -> FloatArray:
    e, x = arc_times(arcs, profile)
    ip: NDArray[np.intp] = np.asarray(arcs.indptr, dtype=np.intp)
    counts = ip[1:] - ip[:-1]
    owner = np.repeat(np.arange(counts.size), counts)
    return np.asarray(
        np.bincount(owner, weights=x - e, minlength=int(arcs.n_points)), dtype=np.float64
    )


@dataclass(frozen=True, eq=False)
class SteadyState:
    """The exact periodic orbit of one robot's field.

    Attributes
    ----------
    peak : ndarray, shape (N,)
        Peak of the periodic field per point (``inf`` where unstable).
    stable : ndarray of bool, shape (N,)
        ``c τ > p T`` (the field forgets its initial value).
    period : float
        Lap time ``T`` (s); the orbit is T-periodic.
    field_at_start : ndarray, shape (N,)
        Periodic field when the robot is at its start (t = 0 mod T).
    time_to_steady : ndarray, shape (N,) or None
        First time (s) from which the field started at ``initial_field`` equals the
        periodic orbit (``inf`` where unstable); None when no initial field was given.
    """

    peak: FloatArray
    stable: NDArray[np.bool_]
    period: float
    field_at_start: FloatArray
    time_to_steady: FloatArray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "peak", frozen(self.peak))
        st = np.array(self.stable, dtype=bool, copy=True)
        st.setflags(write=False)
        object.__setattr__(self, "stable", st)
        object.__setattr__(self, "field_at_start", frozen(self.field_at_start))
        if self.time_to_steady is not None:
            object.__setattr__(self, "time_to_steady", frozen(self.time_to_steady))

    @property
    def peak_field(self) -> float:
        """Largest periodic peak over all points."""
        return float(np.max(self.peak, initial=0.0))


def steady_state_peak(
    arcs: ArcsLike,
    profile: SpeedProfile,
    consumption: ArrayLike,
    production: ArrayLike,
    *,
    start: float = 0.0,
    initial_field: ArrayLike | None = None,
) -> SteadyState:
    r"""Exact steady-state peak of a single robot's field (theory §4.2), without simulating.

    Once stable (``c τ > p T``) the field is T-periodic after finitely many laps. With the
    arcs ``I_1..I_m`` of a point in cyclic order, gaps ``g_j`` (time from the end of
    ``I_j`` to the start of ``I_{j+1}``) and arc times ``d_j``, the peak is the largest
    window that starts at the end of an arc and stops at the start of a later one:

    .. math::

        \bar Z = \max_{s,\,\ell=0..m-1}\; p \sum_{j=s}^{s+\ell} g_j
                 - (c - p) \sum_{j=s+1}^{s+\ell} d_j

    (production during the whole window, consumption during the arcs inside it; windows
    longer than a lap lose ``c τ - p T > 0`` and never win). One arc gives ``p (T - τ)``.

    Parameters
    ----------
    arcs : CoverageArcs
        The robot's coverage arcs (N points).
    profile : SpeedProfile
        Its speed controller.
    consumption, production : array_like, shape (N,) or scalar
        ``c(q)`` and ``p(q)`` in field units per second.
    start : float
        Arc length at t = 0 (only used for ``field_at_start`` and ``time_to_steady``).
    initial_field : float or array_like (N,), optional
        Field at t = 0; gives ``time_to_steady``.

    Returns
    -------
    SteadyState

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> arcs = NS(length=10.0, n_points=1, indptr=np.array([0, 1]),
    ...           start=np.array([2.0]), end=np.array([3.0]))
    >>> ss = steady_state_peak(arcs, SpeedProfile.constant(10.0, 1.0), 20.0, 1.0)
    >>> ss.peak.tolist()                 # p (T - τ) = 1 * (10 - 1)
    [9.0]
    """
    N = int(arcs.n_points)
    c = np.broadcast_to(np.asarray(consumption, dtype=np.float64), (N,))
    p = np.broadcast_to(np.asarray(production, dtype=np.float64), (N,))
    if abs(profile.length - float(arcs.length)) > 1e-9 * max(1.0, float(arcs.length)):
        msg = f"profile length {profile.length} m differs from the path length {arcs.length} m"
        raise InputError(msg)
    T = profile.period
    e, x = arc_times(arcs, profile)
    ip: NDArray[np.intp] = np.asarray(arcs.indptr, dtype=np.intp)
    counts = ip[1:] - ip[:-1]
    owner = np.repeat(np.arange(N), counts)
    tau = np.bincount(owner, weights=x - e, minlength=N)
    stable = c * tau > p * T
    peak = np.where(p > 0, np.inf, 0.0)
    for m in unique(counts[counts > 0]):
        rows = np.flatnonzero(counts == m)
        idx = np.asarray(arcs.indptr)[rows][:, None] + np.arange(m)[None, :]
        ee, xx = e[idx], x[idx]
        d = xx - ee
        # Gap after arc j: to the entry of arc j+1, the last one wrapping to the next lap.
        nxt = np.concatenate((ee[:, 1:], ee[:, :1] + T), axis=1)
        g = nxt - xx
        pp, cc = p[rows][:, None], c[rows][:, None]
        g2 = np.concatenate((g, g), axis=1)
        d2 = np.concatenate((d, d), axis=1)
        G = np.concatenate((np.zeros((rows.size, 1)), np.cumsum(g2, axis=1)), axis=1)
        Dc = np.concatenate((np.zeros((rows.size, 1)), np.cumsum(d2, axis=1)), axis=1)
        best = np.full(rows.size, -np.inf)
        for s in range(m):
            for ell in range(m):
                gsum = G[:, s + ell + 1] - G[:, s]
                dsum = Dc[:, s + ell + 1] - Dc[:, s + 1]
                best = np.maximum(best, pp[:, 0] * gsum - (cc[:, 0] - pp[:, 0]) * dsum)
        peak[rows] = np.maximum(best, 0.0)
    peak = np.where(stable | (p == 0), peak, np.inf)
    peak = np.where(p == 0, 0.0, peak)

    # The periodic field at t = 0: started from 0 one lap earlier it has forgotten nothing
    # that matters (windows longer than a lap never win), so one exact lap from 0 gives it.
    lap = Trajectory.from_profile(profile, start, 3.0 * T)
    cz = c[None, :]
    one = integrate(
        [arcs],
        cz,
        p.copy(),
        [lap],
        0.0,
        T,
        np.zeros(N),
        np.array([0.0, T]),
        chunk_duration=T,
        track_zero=True,
    )
    z_per0 = np.where(stable | (p == 0), one.final, np.inf)
    tts = None
    if initial_field is not None:
        z0 = np.broadcast_to(np.asarray(initial_field, dtype=np.float64), (N,)).copy()
        if not np.all(np.isfinite(z0)) or np.any(z0 < 0):
            msg = "initial_field must be finite and >= 0 at every point"
            raise InputError(msg)
        tts = np.full(N, np.inf)
        ok = stable.copy()
        zp = np.where(ok, z_per0, 0.0)
        # Below the orbit: they meet when the orbit touches zero (the lower one is then 0).
        low = ok & (z0 <= zp)
        run = integrate(
            [arcs],
            cz,
            p.copy(),
            [lap],
            0.0,
            T,
            zp,
            np.array([0.0, T]),
            chunk_duration=T,
            track_zero=True,
        )
        tts[low] = np.where(z0[low] == zp[low], 0.0, run.first_zero[low])
        # Above it: they meet when the field first reaches zero. Skip the laps in which it
        # cannot: without the clamp a lap lowers the field by D = c τ - p T, and inside a
        # lap by at most -trough (the lowest point of the unclamped lap).
        high = ok & (z0 > zp)
        if np.any(high):
            big = float(np.max(c * T)) + 1.0
            free = integrate(
                [arcs],
                cz,
                p.copy(),
                [lap],
                0.0,
                T,
                np.full(N, big),
                np.array([0.0, T]),
                chunk_duration=T,
                track_zero=True,
            )
            m_lap = np.minimum(free.trough - big, 0.0)
            D = np.where(high, c * tau - p * T, 1.0)
            j_star = np.maximum(0.0, np.ceil((z0 + m_lap) / D))
            j0 = np.maximum(0.0, j_star - 1.0)
            zstart = np.where(high, np.maximum(z0 - j0 * D, 0.0), 0.0)
            run2 = integrate(
                [arcs],
                cz,
                p.copy(),
                [lap],
                0.0,
                3.0 * T,
                zstart,
                np.array([0.0, 3.0 * T]),
                chunk_duration=T,
                track_zero=True,
            )
            tts[high] = (run2.first_zero + j0 * T)[high]
        idle = ~stable & (p == 0)  # never covered and nothing produced: the field stays
        tts[idle] = np.where(z0[idle] == 0, 0.0, np.inf)
    return SteadyState(peak, stable, T, z_per0, tts)


def multi_robot_peak_bound(
    arcs: Sequence[ArcsLike],
    profiles: Sequence[SpeedProfile],
    consumption: ArrayLike,
    production: ArrayLike,
) -> FloatArray:
    r"""Per-point bound on the steady-state field of several robots (theory §4.3).

    .. math::

        \bar Z(q) \le \sup_{w \ge 0}\; p\,w - \sum_r c_r \tau_r \lfloor w / T_r \rfloor

    The bracket rises with slope ``p`` between the breakpoints ``w = k T_r`` and drops at
    them, so the supremum is a left limit at a breakpoint, where each floor counts the
    breakpoints strictly below ``w``. Since ``⌊w/T⌋ >= w/T - 1`` the bracket is below
    ``Σ_r c_r τ_r - B_q w`` with ``B_q = Σ_r c_r τ_r / T_r - p``, so only
    ``w <= Σ_r c_r τ_r / B_q`` needs searching. Unstable points (``B_q <= 0``) get ``inf``.

    Parameters
    ----------
    arcs, profiles : sequences of length R
        Coverage arcs and speed profiles per robot.
    consumption : array_like, shape (R, N) or (R,)
        ``c_r(q)``.
    production : array_like, shape (N,) or scalar
        ``p(q)``.

    Returns
    -------
    ndarray, shape (N,)
    """
    N = int(arcs[0].n_points)
    c = np.asarray(consumption, dtype=np.float64)
    if c.ndim == 1:
        c = np.repeat(c[:, None], N, axis=1)
    p = np.broadcast_to(np.asarray(production, dtype=np.float64), (N,))
    T = np.array([pr.period for pr in profiles])
    tau = np.stack([_tau(a, pr) for a, pr in zip(arcs, profiles, strict=True)])
    ct = c * tau  # (R, N) consumption per lap
    B = (ct / T[:, None]).sum(axis=0) - p
    out = np.full(N, np.inf)
    ok = B > 0
    out[p == 0] = 0.0
    ok &= p > 0
    if not np.any(ok):
        return out
    w_max = float(np.max(ct.sum(axis=0)[ok] / B[ok]))
    n_bp = np.ceil(w_max / T).astype(np.int64)
    if int(n_bp.sum()) > _MAX_BREAKPOINTS:
        msg = (
            f"the multi-robot bound needs {int(n_bp.sum())} breakpoints (search range "
            f"{w_max:.4g} s); the stability margin is too small for it to be useful"
        )
        raise InputError(msg)
    w = unique(np.concatenate([np.arange(1, n + 1) * T[r] for r, n in enumerate(n_bp)]))
    cols = np.flatnonzero(ok)
    best = np.zeros(cols.size)
    step = max(1, _MAX_BREAKPOINTS // 4 // max(cols.size, 1))
    for k0 in range(0, w.size, step):
        wk = w[k0 : k0 + step]
        # Breakpoints of robot r strictly below w (left limit); the relative slack treats a
        # breakpoint that coincides with w up to rounding as not yet passed.
        n_below = np.ceil(wk[None, :] / T[:, None] * (1 - 1e-12)) - 1.0  # (R, W)
        val = p[cols][:, None] * wk[None, :] - ct[:, cols].T @ n_below
        best = np.maximum(best, val.max(axis=1))
    out[cols] = best
    return out
