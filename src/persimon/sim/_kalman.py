"""The Kalman variance field (theory §9): exact event-to-event integration, no time step.

Each point's variance obeys ``dP/dt = W − I(t) P²`` with ``I(t) = Σ 1/V_r`` over the robots
covering it. On a stretch of constant ``I`` the flow is the linear-fractional map

    P ↦ (P + W t g) / (I t g P + 1),     g = tanh(x) / x,   x = t √(W I)

(``exp(t [[0, W], [I, 0]])`` divided by ``cosh x``: exact, and finite for every
``W, I ≥ 0`` and ``t``, including the limits ``I = 0``: ``P + W t`` and ``W = 0``:
``P / (1 + I P t)``). ``P`` is monotone on each stretch, so a point's extrema are attained at
event times: the integrator visits the events of every point in order, vectorised over points.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.errors import InputError
from persimon.motion import Trajectory
from persimon.sim._events import ArcsLike, point_events
from persimon.sim._result import SimulationResult
from persimon.sim._simulate import _per_point, run_window

__all__ = [
    "kalman_lap_peaks",
    "kalman_periodic_state",
    "riccati_step",
    "simulate_kalman_arrays",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Points x columns integrated at once (bounds memory independently of N and the horizon).
_CELL_BUDGET = 1 << 21


def _g(x: FloatArray) -> FloatArray:
    """``tanh(x) / x`` with its limit 1 at 0 (series below 1e-4: error < 1e-17)."""
    out = np.ones_like(x)
    big = x > 1e-4
    out[big] = np.tanh(x[big]) / x[big]
    small = ~big
    out[small] = 1.0 - x[small] ** 2 / 3.0
    return out


def riccati_step(P: ArrayLike, W: ArrayLike, info: ArrayLike, t: ArrayLike) -> FloatArray:
    """Exact variance after ``t`` seconds of ``dP/dt = W − info · P²`` from ``P``.

    Examples
    --------
    >>> float(riccati_step(2.0, 1.0, 0.0, 3.0))          # unobserved: P + W t
    5.0
    >>> float(riccati_step(2.0, 0.0, 1.0, 1.0))          # no process noise: P / (1 + I P t)
    0.6666666666666666
    >>> round(float(riccati_step(9.0, 1.0, 1.0, 50.0)), 12)   # converges to √(W / I)
    1.0
    """
    P = np.asarray(P, dtype=np.float64)
    W = np.asarray(W, dtype=np.float64)
    info = np.asarray(info, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    shape = np.broadcast_shapes(P.shape, W.shape, info.shape, t.shape)
    P, W, info, t = (np.broadcast_to(a, shape).astype(np.float64) for a in (P, W, info, t))
    g = _g(t * np.sqrt(W * info))
    return np.asarray((P + W * t * g) / (info * t * g * P + 1.0))


def simulate_kalman_arrays(
    arcs: Sequence[ArcsLike],
    trajectories: Sequence[Trajectory],
    duration: float,
    *,
    process_noise: ArrayLike,
    measurement_noise: ArrayLike,
    initial_variance: ArrayLike = 0.0,
    t_start: float | None = None,
    samples: int = 500,
    snapshot_times: ArrayLike | None = None,
    names: Sequence[str] | None = None,
) -> SimulationResult:
    """Exact simulation of the Kalman variance field (theory §9) on arrays.

    Parameters
    ----------
    arcs : sequence of CoverageArcs, length R
        Coverage arcs of each robot over the same N points.
    trajectories : sequence of Trajectory, length R
        Each robot's motion; must span ``[t_start, t_start + duration]``.
    duration : float
        Seconds (> 0).
    process_noise : float or array_like (N,)
        ``W`` (variance units / s, >= 0).
    measurement_noise : float, (R,), (N,) or (R, N)
        ``V`` (variance units · s, > 0) of each robot's observation of each point.
    initial_variance : float or array_like (N,)
        ``P(t_start)`` (>= 0).
    samples : int
        Number of evenly spaced sample times for ``max_field`` (>= 2).
    snapshot_times : array_like, optional
        Times at which the whole field is kept.

    Returns
    -------
    SimulationResult
        ``peak_field``, ``peak_per_point``, ``max_field`` etc. of the variance;
        ``metadata["field"] == "kalman"``. Every value is exact (closed form per stretch).

    Examples
    --------
    One arc of 2 s per 10 s lap (a robot at 1 m/s on a 10 m loop, the arc ``[3, 5]`` m),
    ``W = V = 1``, started on the periodic orbit (5 s after the trough 1.0297631918 of
    theory §9): every lap peaks at the hand-derived 9.0297631918.

    >>> from persimon.motion import SpeedProfile, Trajectory
    >>> class Arcs:
    ...     length, n_points = 10.0, 1
    ...     indptr, start, end = np.array([0, 1]), np.array([3.0]), np.array([5.0])
    >>> tr = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), start=0.0, duration=400.0)
    >>> res = simulate_kalman_arrays([Arcs()], [tr], 400.0, process_noise=1.0,
    ...                              measurement_noise=1.0, initial_variance=6.0297631918)
    >>> round(res.peak_field, 10)
    9.0297631918
    """
    R = len(arcs)
    if R == 0 or len(trajectories) != R:
        msg = f"need one trajectory per robot (got {R} arcs, {len(trajectories)} trajectories)"
        raise InputError(msg)
    N = int(arcs[0].n_points)
    W = _per_point(process_noise, N, "process noise")
    V = np.asarray(measurement_noise, dtype=np.float64)
    if V.ndim == 0:
        V = np.full((R, N), float(V))
    elif V.shape == (R,):
        V = np.repeat(V[:, None], N, axis=1)
    elif V.shape == (N,):
        V = np.repeat(V[None, :], R, axis=0)
    if V.shape != (R, N) or not np.all(np.isfinite(V)) or np.any(V <= 0):
        msg = f"measurement noise must be finite values > 0 of shape ({R}, {N}) (got {V.shape})"
        raise InputError(msg)
    P0 = _per_point(initial_variance, N, "initial variance")
    duration = float(duration)
    if not (np.isfinite(duration) and duration > 0):
        msg = f"duration must be a time > 0 s (got {duration})"
        raise InputError(msg)
    t0, t1 = run_window(trajectories, duration, t_start)
    if int(samples) < 2:
        msg = f"samples must be >= 2 (got {samples})"
        raise InputError(msg)
    times = np.linspace(t0, t1, int(samples))
    snap_t = None
    if snapshot_times is not None:
        snap_t = np.clip(np.sort(np.asarray(snapshot_times, dtype=np.float64).ravel()), t0, t1)
        times = np.union1d(times, snap_t)
    ep, et, edI, edn, _, n_events = point_events(arcs, trajectories, 1.0 / V, t0, t1)

    peak = P0.copy()
    peak_time = np.full(N, t0)
    final = np.empty(N)
    sample_max = np.zeros(times.size)
    snaps = np.zeros((0 if snap_t is None else snap_t.size, N))
    snap_cols = None if snap_t is None else np.searchsorted(times, snap_t)
    counts = np.bincount(ep, minlength=N)
    starts = np.concatenate([[0], np.cumsum(counts)])
    per_point_cols = counts + times.size + 1
    block = max(1, _CELL_BUDGET // int(per_point_cols.max(initial=1)))
    for lo in range(0, N, block):
        hi = min(N, lo + block)
        _integrate_block(
            lo, hi, starts, et, edI, edn, W, P0, times, t1,
            peak, peak_time, final, sample_max, snaps, snap_cols,
        )
    return SimulationResult(
        duration=duration,
        peak_field=float(peak.max(initial=0.0)),
        final_field=final,
        peak_per_point=peak,
        times=times,
        max_field=sample_max,
        robot_names=tuple(names) if names is not None else tuple(f"robot{r}" for r in range(R)),
        trajectories=tuple(trajectories),
        t_start=t0,
        peak_time=peak_time,
        n_coverage_events=n_events,
        snapshot_times=snap_t,
        snapshots=snaps if snap_t is not None else None,
        metadata={"field": "kalman", "production": "kalman variance"},
    )


def _integrate_block(
    lo: int,
    hi: int,
    starts: IntArray,
    et: FloatArray,
    edI: FloatArray,
    edn: IntArray,
    W: FloatArray,
    P0: FloatArray,
    times: FloatArray,
    t1: float,
    peak: FloatArray,
    peak_time: FloatArray,
    final: FloatArray,
    sample_max: FloatArray,
    snaps: FloatArray,
    snap_cols: IntArray | None,
) -> None:
    """Integrate points ``lo:hi``: a padded (points x columns) table of stretch ends.

    Columns of a point are its information changes merged with the sample times, in time
    order; column value = (time, information after it, is-sample index or -1). Padding
    repeats the end time with zero duration, which the map leaves unchanged.
    """
    n = hi - lo
    S = times.size
    k = starts[hi] - starts[lo]
    seg = slice(starts[lo], starts[hi])
    owner = np.repeat(np.arange(n), np.diff(starts[lo : hi + 1]))
    # Information level just after each event: running sums within each point. Counts are
    # integers, so "nobody covers" is exact and float drift cannot leave a phantom I > 0.
    dI, dn = edI[seg], edn[seg]
    cI = np.cumsum(dI)
    cn = np.cumsum(dn)
    first = starts[lo : hi] - starts[lo]
    has = np.diff(starts[lo : hi + 1]) > 0
    base_I = np.zeros(n)
    base_n = np.zeros(n, np.intp)
    base_I[has] = np.where(first[has] > 0, cI[first[has] - 1], 0.0)
    base_n[has] = np.where(first[has] > 0, cn[first[has] - 1], 0)
    lvl_I = cI - base_I[owner]
    lvl_n = cn - base_n[owner]
    lvl_I = np.where(lvl_n > 0, np.maximum(lvl_I, 0.0), 0.0)
    # Merge events and samples per point: key (owner, time, kind) with samples after events
    # at equal times (a sample at an entry time sees the field at that instant either way).
    ev_t = et[seg]
    all_owner = np.concatenate([owner, np.repeat(np.arange(n), S)])
    all_t = np.concatenate([ev_t, np.tile(times, n)])
    all_kind = np.concatenate([np.full(k, -1, np.intp), np.tile(np.arange(S), n)])
    all_I = np.concatenate([lvl_I, np.full(n * S, np.nan)])
    order = np.lexsort((all_kind, all_t, all_owner))
    all_owner, all_t, all_kind, all_I = (
        all_owner[order], all_t[order], all_kind[order], all_I[order]
    )
    # A sample keeps the information level in force: forward-fill within each point.
    cols = np.diff(np.concatenate([[0], np.cumsum(np.bincount(all_owner, minlength=n))]))
    C = int(cols.max(initial=0))
    pos = np.arange(all_t.size) - np.repeat(np.cumsum(cols) - cols, cols)
    T = np.full((n, C), t1)
    Ilev = np.full((n, C), np.nan)
    K = np.full((n, C), -2, np.intp)
    T[all_owner, pos] = all_t
    Ilev[all_owner, pos] = all_I
    K[all_owner, pos] = all_kind
    P = P0[lo:hi].copy()
    Wb = W[lo:hi]
    I_now = np.zeros(n)
    t_now = np.full(n, times[0])
    pk = peak[lo:hi]
    pkt = peak_time[lo:hi]
    for j in range(C):
        dt = np.maximum(T[:, j] - t_now, 0.0)
        P = riccati_step(P, Wb, I_now, dt)
        t_now = np.maximum(t_now, T[:, j])
        better = pk < P
        pk[better] = P[better]
        pkt[better] = t_now[better]
        lev = Ilev[:, j]
        upd = ~np.isnan(lev)
        I_now[upd] = lev[upd]
        smp = K[:, j] >= 0
        if smp.any():
            idx = K[smp, j]
            np.maximum.at(sample_max, idx, P[smp])
            if snap_cols is not None and snap_cols.size:
                hit = np.isin(idx, snap_cols)
                if hit.any():
                    rows = np.flatnonzero(smp)[hit]
                    which = np.searchsorted(snap_cols, idx[hit])
                    snaps[which, lo + rows] = P[rows]
    P = riccati_step(P, Wb, I_now, np.maximum(t1 - t_now, 0.0))
    final[lo:hi] = P
    better = pk < P
    pk[better] = P[better]
    pkt[better] = t1


def kalman_lap_peaks(
    arc_times: Sequence[tuple[FloatArray, FloatArray]],
    period: float,
    process_noise: ArrayLike,
    info: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Exact periodic steady state of one robot's variance field (theory §9).

    Parameters
    ----------
    arc_times : sequence of (entry, exit) arrays, one per point
        Entry and exit times (s) within one lap ``[0, period)``; arcs of a point are disjoint
        and sorted, an exit may exceed ``period`` for a wrap-around arc.
    period : float
        Lap time ``T`` (s).
    process_noise : float or (N,)
    info : float or (N,)
        ``1 / V`` of the robot at each point.

    Returns
    -------
    peak, trough : ndarray (N,)
        Steady-state maximum and minimum variance of each point (``inf`` for a point never
        covered with ``W > 0``).

    Examples
    --------
    >>> pk, lo = kalman_lap_peaks([(np.array([0.0]), np.array([2.0]))], 10.0, 1.0, 1.0)
    >>> round(float(pk[0]), 10), round(float(lo[0]), 10)
    (9.0297631918, 1.0297631918)
    """
    N = len(arc_times)
    W = np.broadcast_to(np.asarray(process_noise, dtype=np.float64), (N,))
    inf_ = np.broadcast_to(np.asarray(info, dtype=np.float64), (N,))
    peak = np.empty(N)
    trough = np.empty(N)
    for i, (en, ex) in enumerate(arc_times):
        en = np.asarray(en, dtype=np.float64)
        ex = np.asarray(ex, dtype=np.float64)
        if en.size == 0:
            peak[i] = trough[i] = np.inf if W[i] > 0 else 0.0
            continue
        # Lap map from the end of the last arc: gaps and covers in cyclic order.
        gaps = np.append(en[1:], en[0] + period) - ex
        covs = ex - en
        # Compose 2x2 matrices (normalised) from exit of the last arc around to itself.
        M = np.eye(2)
        for g_, c_ in zip(np.roll(gaps, 1), covs, strict=True):
            M = _mat(W[i], 0.0, g_) @ M
            M = _mat(W[i], inf_[i], c_) @ M
            M /= np.abs(M).max()
        # Fixed point of P ↦ (a P + b)/(c P + d): c P² + (d − a) P − b = 0, the root >= 0.
        a, b, c, d = M[0, 0], M[0, 1], M[1, 0], M[1, 1]
        if c > 0:
            disc = (d - a) ** 2 + 4.0 * b * c
            P = 2.0 * b / ((d - a) + np.sqrt(disc)) if (d - a) > 0 else (
                ((a - d) + np.sqrt(disc)) / (2.0 * c)
            )
        else:
            P = b / (d - a) if d > a else np.inf
        lo = hi = float(P)
        for g_, c_ in zip(np.roll(gaps, 1), covs, strict=True):
            P = float(riccati_step(P, W[i], 0.0, g_))
            hi = max(hi, P)
            P = float(riccati_step(P, W[i], inf_[i], c_))
            lo = min(lo, P)
        peak[i], trough[i] = hi, lo
    return peak, trough


def _mat(W: float, info: float, t: float) -> FloatArray:
    """``exp(t [[0, W], [I, 0]]) / cosh`` as a 2x2 matrix."""
    g = float(_g(np.array([t * np.sqrt(W * info)]))[0])
    return np.array([[1.0, W * t * g], [info * t * g, 1.0]])


def kalman_periodic_state(
    arcs: Sequence[ArcsLike],
    trajectories: Sequence[Trajectory],
    period: float,
    *,
    process_noise: ArrayLike,
    measurement_noise: ArrayLike,
    t_start: float = 0.0,
    samples: int = 50,
) -> tuple[FloatArray, SimulationResult]:
    """Periodic steady state of several robots' variance field with a common period (§9).

    The lap map of each point over ``[t_start, t_start + period]`` is the product of the
    Möbius maps of its stretches between footprint events (every robot's, information
    adding); its positive fixed point is the variance at ``t_start`` on the periodic orbit.
    The exact event simulator then runs one period from it, and its return to the same state
    (checked to ``1e-9`` relative) certifies the orbit: the run's ``peak_per_point`` is the
    steady-state peak of each point (``inf`` where ``W > 0`` and no robot ever covers it).

    Returns
    -------
    P0 : ndarray (N,)
        Variance at ``t_start`` on the periodic orbit.
    result : SimulationResult
        The exact run over one period from ``P0``.

    Raises
    ------
    InputError
        The run does not return to ``P0`` (the motions are not ``period``-periodic).

    Examples
    --------
    Two robots half a period apart on a 20 s lap see the point of the §9 example every 10 s:
    the steady state is the single robot's 9.0297631918 peak at twice the lap rate.

    >>> from persimon.motion import SpeedProfile, Trajectory
    >>> class Arcs:
    ...     length, n_points = 20.0, 1
    ...     indptr, start, end = np.array([0, 1]), np.array([3.0]), np.array([5.0])
    >>> pr = SpeedProfile.constant(20.0, 1.0)
    >>> trs = [Trajectory.from_profile(pr, start=s, duration=40.0) for s in (0.0, 10.0)]
    >>> P0, res = kalman_periodic_state([Arcs(), Arcs()], trs, 20.0, process_noise=1.0,
    ...                                 measurement_noise=1.0)
    >>> round(res.peak_field, 10)
    9.0297631918
    """
    R = len(arcs)
    N = int(arcs[0].n_points)
    W = _per_point(process_noise, N, "process noise")
    V = np.broadcast_to(np.asarray(measurement_noise, dtype=np.float64), (N,))
    if R == 0 or not np.all(np.isfinite(V)) or np.any(V <= 0):
        msg = "measurement noise must be finite values > 0, one per point (or one number)"
        raise InputError(msg)
    T = float(period)
    t0, t1 = float(t_start), float(t_start) + T
    info = np.broadcast_to(1.0 / V, (R, N))
    ep, et, _, edn, _, _ = point_events(arcs, trajectories, np.ascontiguousarray(info), t0, t1)
    counts = np.bincount(ep, minlength=N)
    C = int(counts.max(initial=0)) + 1
    # Stretch table: column j of point i runs from its event j-1 (t0 for j = 0) to event j
    # (t1 past the last), at the coverage level after event j-1; padding has zero length.
    pos = np.arange(ep.size) - np.repeat(np.cumsum(counts) - counts, counts)
    ends = np.full((N, C), t1)
    ends[ep, pos] = et
    level = np.zeros((N, C), np.intp)
    level[ep, pos + 1] = edn
    level = np.cumsum(level, axis=1)
    begin = np.concatenate([np.full((N, 1), t0), ends[:, :-1]], axis=1)
    dur = np.maximum(ends - begin, 0.0)
    a, b, c, d = np.ones(N), np.zeros(N), np.zeros(N), np.ones(N)
    for j in range(C):
        I_j = np.where(level[:, j] > 0, level[:, j] / V, 0.0)
        g = _g(dur[:, j] * np.sqrt(W * I_j))
        p, q = W * dur[:, j] * g, I_j * dur[:, j] * g
        a, b, c, d = a + p * c, b + p * d, q * a + c, q * b + d
        s = np.maximum.reduce([a, b, c, d])
        a, b, c, d = a / s, b / s, c / s, d / s
    # Fixed point of P -> (a P + b) / (c P + d): c P² + (d − a) P − b = 0, the root >= 0
    # (the form without cancellation on each side of d = a).
    dm = d - a
    disc = np.sqrt(dm * dm + 4.0 * b * c)
    with np.errstate(divide="ignore", invalid="ignore"):
        P0 = np.where(dm > 0, 2.0 * b / (dm + disc), (disc - dm) / (2.0 * c))
    P0 = np.where(W > 0, np.where(c > 0, P0, np.inf), 0.0)
    finite = np.isfinite(P0)
    res = simulate_kalman_arrays(
        arcs, trajectories, T, process_noise=W, measurement_noise=V,
        initial_variance=np.where(finite, P0, 0.0), t_start=t0, samples=samples,
    )
    back = res.final_field[finite]
    if not np.allclose(back, P0[finite], rtol=1e-9, atol=1e-12 * max(1.0, float(W.max()) * T)):
        worst = float(np.max(np.abs(back - P0[finite]) / np.maximum(P0[finite], 1e-300)))
        msg = (
            f"the motions are not {T:g} s-periodic: one period from the lap map's fixed point "
            f"does not return to it (relative difference {worst:.3g})"
        )
        raise InputError(msg)
    if not finite.all():
        res = _with_infinite(res, ~finite)
    return P0, res


def _with_infinite(res: SimulationResult, never: NDArray[np.bool_]) -> SimulationResult:
    """``res`` with ``peak_per_point = inf`` where a point's variance grows without bound."""
    from dataclasses import replace

    pk = np.where(never, np.inf, res.peak_per_point)
    return replace(res, peak_per_point=pk, peak_field=float(pk.max(initial=0.0)))
