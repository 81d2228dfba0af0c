"""The exact event-driven field integrator (array level).

Between two events (a footprint entering or leaving a point, a production deposit, a
sample time, a chunk end) the net rate at a point is constant, so the clamped field obeys
the Lindley recursion ``Z_n = max(0, Z_{n-1} + x_n)`` with ``x_n = J_n + R_n Δ_n`` (a
deposit ``J_n >= 0`` at the start of the stretch, then rate ``R_n`` for ``Δ_n`` seconds).
Its closed form ``Z_n = S_n - min(-Z_0, min_{k<=n} S_k)`` (``S`` the running sum of ``x``)
turns the recursion into two cumulative scans along each row of a padded
(points x events) matrix, so every point of a block is integrated at once.
Time is processed in chunks carrying ``Z``, so memory stays bounded on long horizons.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from persimon.motion import Trajectory
from persimon.sim._scan import HAVE_NUMBA, FusedScan, lap_window

__all__ = [
    "ArcsLike",
    "DepositSource",
    "Outcome",
    "coverage_intervals",
    "covered_intervals",
    "integrate",
    "point_events",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Number of matrix cells (points x columns) integrated at once; bounds peak memory
#: to a few tens of MB independent of horizon and point count.
_CELL_BUDGET = 1 << 20
#: Target mean number of coverage/deposit events per point in one time chunk.
_EVENTS_PER_CHUNK = 24.0
#: Expected point-events from which the compiled scan is used by default.
_NUMBA_MIN_EVENTS = 200_000
#: Mean events per point and sample times in one time chunk of the compiled scan.
_FUSED_EVENTS_PER_CHUNK = 24.0
_FUSED_SAMPLES_PER_CHUNK = 64
#: Target number of sample times in one time chunk.
_SAMPLES_PER_CHUNK = 32


class ArcsLike(Protocol):
    """What the integrator needs from :class:`persimon.geometry.CoverageArcs`."""

    @property
    def length(self) -> float: ...
    @property
    def n_points(self) -> int: ...
    @property
    def indptr(self) -> NDArray[Any]: ...
    @property
    def start(self) -> NDArray[Any]: ...
    @property
    def end(self) -> NDArray[Any]: ...


def arc_points(arcs: ArcsLike) -> IntArray:
    """Point index of every arc row, shape (K,)."""
    indptr = np.asarray(arcs.indptr, dtype=np.intp)
    return np.repeat(np.arange(indptr.size - 1, dtype=np.intp), np.diff(indptr))


def coverage_intervals(
    arcs: ArcsLike, traj: Trajectory, ta: float, tb: float, points: IntArray | None = None
) -> tuple[IntArray, FloatArray, FloatArray, int]:
    """Time intervals in ``[ta, tb]`` during which the footprint covers each point.

    For arc ``[a, b]`` and lap ``k`` the robot covers the point while
    ``a + kL <= s(t) <= b + kL``; since ``s`` is non-decreasing that set is the interval
    from the first time ``s`` reaches ``a + kL`` to the last time ``s <= b + kL`` (a stop
    inside the arc keeps the point covered).

    Returns
    -------
    point, entry, exit : ndarray, shape (M,)
        Point index and clipped entry/exit times (s) with ``entry < exit``.
    n_events : int
        Entries and exits that are real footprint events (not clipping at ``ta``/``tb``).
    """
    L = float(arcs.length)
    a = np.asarray(arcs.start, dtype=np.float64)
    b = np.asarray(arcs.end, dtype=np.float64)
    pt = arc_points(arcs) if points is None else points
    s_lo, s_hi = lap_window(traj, ta, tb)
    # A small slack on the lap bounds absorbs rounding; empty intervals are dropped below.
    k_min = np.ceil((s_lo - b) / L - 1e-9).astype(np.int64)
    k_max = np.floor((s_hi - a) / L + 1e-9).astype(np.int64)
    n_k = np.maximum(k_max - k_min + 1, 0)
    total = int(n_k.sum())
    rows = np.repeat(np.arange(a.size), n_k)
    offs = np.arange(total) - np.repeat(np.cumsum(n_k) - n_k, n_k)
    k = (k_min[rows] + offs).astype(np.float64)
    lo = a[rows] + k * L
    hi = b[rows] + k * L
    entry_raw = traj.time_at(lo)
    exit_raw = traj.last_time_at(hi)
    entry = np.maximum(entry_raw, ta)
    exit_ = np.minimum(exit_raw, tb)
    keep = exit_ > entry
    entry_raw, exit_raw = entry_raw[keep], exit_raw[keep]
    # An entry at the trajectory's first knot (the robot starts inside the arc) or an exit at
    # its last knot (still inside at the end) is the run's clipping, not a footprint event.
    n_events = int(
        np.count_nonzero((entry_raw >= ta) & (entry_raw > traj.t0))
        + np.count_nonzero((exit_raw <= tb) & (exit_raw < traj.t_end))
    )
    return pt[rows[keep]], entry[keep], exit_[keep], n_events



def point_events(
    arcs: Sequence[ArcsLike],
    trajectories: Sequence[Trajectory],
    weight: FloatArray,
    t0: float,
    t1: float,
) -> tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray, int]:
    """Every footprint entry and exit in ``[t0, t1]`` of every robot, per point in time order.

    ``weight (R, N)`` is what a covering robot contributes at each point (a consumption rate,
    an information rate); robots with weight 0 at a point do not serve it and give no event.
    Returns ``(point, time, change of the covering weight, step, robot, n_events)``, where
    ``step`` is +1 for an entry and -1 for an exit, sorted by point, time and step (exits
    first at equal times, so a hand-over never looks like an uncovered instant in reverse);
    ``n_events`` counts the real footprint events as :func:`coverage_intervals` does.
    """
    pts, times, dw, step, rob = [], [], [], [], []
    n_events = 0
    for r, (a, tr) in enumerate(zip(arcs, trajectories, strict=True)):
        pt, entry, exit_, ne = coverage_intervals(a, tr, t0, t1)
        n_events += ne
        w = weight[r, pt]
        served = w > 0
        pt, entry, exit_, w = pt[served], entry[served], exit_[served], w[served]
        one = np.ones(pt.size, np.intp)
        pts += [pt, pt]
        times += [entry, exit_]
        dw += [w, -w]
        step += [one, -one]
        rob += [r * one, r * one]
    if not pts:
        z, zi = np.zeros(0), np.zeros(0, np.intp)
        return zi, z, z, zi, zi, 0
    p = np.concatenate(pts)
    t = np.concatenate(times)
    k = np.concatenate(step)
    order = np.lexsort((k, t, p))
    return (p[order], t[order], np.concatenate(dw)[order], k[order],
            np.concatenate(rob)[order], n_events)

class DepositSource:
    """Compound Poisson production: reproducible deposits at every point.

    Deposits at point ``i`` arrive as a Poisson process of rate ``λ_i = rate_scale · p_i``
    per second with exponential sizes of mean ``1 / rate_scale`` field units, so the mean
    production rate is ``p_i``. Time is cut into fixed windows aligned to ``t = 0`` and
    each window draws from its own generator seeded by ``(seed, window)``, so a run split
    in two draws exactly the deposits of the single run.
    """

    def __init__(self, production: FloatArray, rate_scale: float, seed: int | None) -> None:
        self.rate = rate_scale * np.asarray(production, dtype=np.float64)
        self.mean_size = 1.0 / rate_scale
        self.seed = int(np.random.SeedSequence().entropy if seed is None else seed)  # type: ignore[arg-type]
        total = float(self.rate.sum())
        # Window length: a power of two near 2**14 deposits per window over all points.
        self.window = 2.0 ** np.round(np.log2(2.0**14 / total)) if total > 0 else np.inf
        self._cache: tuple[int, IntArray, FloatArray, FloatArray] | None = None

    @property
    def total_rate(self) -> float:
        """Expected deposits per second over all points."""
        return float(self.rate.sum())

    def _window(self, w: int) -> tuple[IntArray, FloatArray, FloatArray]:
        if self._cache is not None and self._cache[0] == w:
            return self._cache[1], self._cache[2], self._cache[3]
        key = (0, w) if w >= 0 else (1, -w)
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=key))
        counts = rng.poisson(self.rate * self.window)
        pt = np.repeat(np.arange(self.rate.size, dtype=np.intp), counts)
        t = (w + rng.random(pt.size)) * self.window
        size = rng.exponential(self.mean_size, pt.size)
        # Time order, so that a chunk's deposits are one slice (found by bisection).
        order = np.argsort(t, kind="stable")
        pt, t, size = pt[order], t[order], size[order]
        self._cache = (w, pt, t, size)
        return pt, t, size

    def between(self, ta: float, tb: float) -> tuple[IntArray, FloatArray, FloatArray]:
        """Deposits with ``ta <= t < tb``: point index, time (s), size (field units)."""
        if not np.isfinite(self.window):
            e = np.empty(0)
            return np.empty(0, dtype=np.intp), e, e
        parts = []
        for w in range(int(np.floor(ta / self.window)), int(np.floor(tb / self.window)) + 1):
            pt, t, size = self._window(w)
            lo, hi = np.searchsorted(t, [ta, tb], side="left")
            parts.append((pt[lo:hi], t[lo:hi], size[lo:hi]))
        return (
            np.concatenate([p[0] for p in parts]),
            np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2] for p in parts]),
        )


@dataclass
class Outcome:
    """Raw result of :func:`integrate` (all arrays per point unless stated)."""

    final: FloatArray
    peak: FloatArray
    peak_time: FloatArray
    first_zero: FloatArray
    trough: FloatArray
    sample_max: FloatArray  # (S,)
    snapshots: FloatArray | None  # (n_snap, N)
    n_coverage_events: int
    n_deposits: int


def integrate(
    arcs: Sequence[ArcsLike],
    consumption: FloatArray,
    production: FloatArray,
    trajectories: Sequence[Trajectory],
    t_start: float,
    t_end: float,
    z0: FloatArray,
    sample_times: FloatArray,
    *,
    deposits: DepositSource | None = None,
    snapshot_index: IntArray | None = None,
    chunk_duration: float | None = None,
    progress: Callable[[float], None] | None = None,
    track_zero: bool = False,
    backend: str | None = None,
) -> Outcome:
    """Integrate the clamped field exactly on ``[t_start, t_end]``.

    ``production`` is the deterministic rate (0 with ``deposits``), ``consumption`` is
    (R, N), ``sample_times`` sorted within ``[t_start, t_end]``; ``snapshot_index`` picks
    the sample times at which the whole field is kept; ``track_zero`` also records the
    first time each point's field is 0 and its lowest value (``first_zero``, ``trough``).
    ``backend``: ``"numba"`` scans each point's events in compiled code (``persimon[fast]``),
    ``"numpy"`` uses the padded-matrix scan; both give the same field to rounding. By default
    numba is used when it is installed and the run has at least :data:`_NUMBA_MIN_EVENTS`
    expected events (below that, loading the compiled code costs more than it saves).
    """
    N = int(production.size)
    R = len(arcs)
    pts = [arc_points(a) for a in arcs]
    rate = 0.0  # expected events per second over all points
    for r in range(R):
        tr = trajectories[r]
        laps = (tr.position(t_end) - tr.position(t_start)) / arcs[r].length
        rate += 2.0 * pts[r].size * max(float(laps), 1.0) / (t_end - t_start)
    if deposits is not None:
        rate += deposits.total_rate
    if backend is None:
        many = rate * (t_end - t_start) >= _NUMBA_MIN_EVENTS
        backend = "numba" if HAVE_NUMBA and many else "numpy"
    if backend not in ("numba", "numpy") or (backend == "numba" and not HAVE_NUMBA):
        msg = f"backend must be 'numpy' or, with numba installed, 'numba' (got {backend!r})"
        raise ValueError(msg)
    if chunk_duration is None:
        per_point = rate / max(N, 1)
        # Few points: longer chunks (the per-chunk overhead would dominate otherwise).
        target = max(_EVENTS_PER_CHUNK, _CELL_BUDGET / 4 / max(N, 1))
        per_chunk = _SAMPLES_PER_CHUNK
        if backend == "numba":
            # No matrix and no chunk-wide arrays: the chunk trades the pass over every
            # point's arcs (paid per chunk) against the insertion of its events (quadratic
            # in the events per point); samples per chunk matter less (measured).
            target, per_chunk = _FUSED_EVENTS_PER_CHUNK, _FUSED_SAMPLES_PER_CHUNK
        chunk_duration = (t_end - t_start) if per_point <= 0 else target / per_point
        # Few samples per chunk keep the evaluation at samples cheap: rows that cannot hold
        # the maximum are skipped against a bound that is tighter over a short chunk.
        span = (t_end - t_start) * per_chunk / max(sample_times.size, 1)
        chunk_duration = min(chunk_duration, span)
    n_chunks = max(1, int(np.ceil((t_end - t_start) / chunk_duration - 1e-9)))
    edges = np.linspace(t_start, t_end, n_chunks + 1)

    z = np.array(z0, dtype=np.float64, copy=True)
    peak = z.copy()
    peak_time = np.full(N, float(t_start))
    first_zero = np.where(z == 0, float(t_start), np.inf)
    trough = z.copy()
    S_all = sample_times.size
    sample_max = np.zeros(S_all)
    snap_rows = None if snapshot_index is None else np.asarray(snapshot_index, dtype=np.intp)
    snapshots = None if snap_rows is None else np.zeros((snap_rows.size, N))
    n_cov = 0
    n_dep = 0
    fused = None
    if backend == "numba":
        fused = FusedScan(arcs, trajectories, consumption)
        # The field at the start is z0: exact at samples there, before any chunk.
        sample_max[sample_times <= t_start] = float(z.max(initial=0.0))

    for c in range(n_chunks):
        ta, tb = float(edges[c]), float(edges[c + 1])
        last = c == n_chunks - 1
        js = int(np.searchsorted(sample_times, ta, side="left"))
        je = int(np.searchsorted(sample_times, tb, side="right" if last else "left"))
        ts = sample_times[js:je]
        if fused is not None:
            dep = None
            if deposits is not None:
                dep = deposits.between(ta, tb)
                n_dep += dep[0].size
            n_cov += fused.chunk(ta, tb, production, z, peak, peak_time, first_zero, trough,
                                 track_zero, ts, js, sample_max, snap_rows, snapshots, dep,
                                 t_exact=t_start)
            if progress is not None:
                progress((tb - t_start) / (t_end - t_start))
            continue
        ev_p, ev_t, ev_d, ev_j = [], [], [], []
        for r in range(R):
            p_i, t_in, t_out, n_ev = coverage_intervals(arcs[r], trajectories[r], ta, tb, pts[r])
            n_cov += n_ev
            cr = consumption[r, p_i]
            ev_p += [p_i, p_i]
            ev_t += [t_in, t_out]
            ev_d += [-cr, cr]
            ev_j += [np.zeros(p_i.size), np.zeros(p_i.size)]
        if deposits is not None:
            d_p, d_t, d_s = deposits.between(ta, tb)
            n_dep += d_p.size
            ev_p.append(d_p)
            ev_t.append(d_t)
            ev_d.append(np.zeros(d_p.size))
            ev_j.append(d_s)
        P = _joined(ev_p, np.intp)
        Tm, D, Jm = _joined(ev_t), _joined(ev_d), _joined(ev_j)
        # Group by point only: the events arrive as 2R (or 2R + 1) runs already sorted by
        # point, which a stable merge sort exploits; times are sorted per row later.
        order = np.argsort(P, kind="stable")
        P, Tm, D, Jm = P[order], Tm[order], D[order], Jm[order]
        counts = np.bincount(P, minlength=N)
        eptr = np.concatenate(([0], np.cumsum(counts)))
        width = int(counts.max(initial=0)) + 2
        block = max(1, _CELL_BUDGET // (width + ts.size + 1))
        for i0 in range(0, N, block):
            i1 = min(N, i0 + block)
            _block(
                i0, i1, ta, tb, P[eptr[i0]:eptr[i1]], Tm[eptr[i0]:eptr[i1]],
                D[eptr[i0]:eptr[i1]], Jm[eptr[i0]:eptr[i1]], eptr[i0:i1 + 1], counts[i0:i1],
                production[i0:i1], z, peak, peak_time, first_zero, trough, ts, js,
                sample_max, snap_rows, snapshots, track_zero,
            )
        if progress is not None:
            progress((tb - t_start) / (t_end - t_start))
    return Outcome(z, peak, peak_time, first_zero, trough, sample_max, snapshots, n_cov, n_dep)


def _joined(parts: list[NDArray[Any]], dtype: Any = np.float64) -> NDArray[Any]:
    """The parts end to end (no copy for a single part)."""
    if len(parts) == 1:
        return parts[0]
    return np.concatenate(parts) if parts else np.empty(0, dtype=dtype)


def _block(
    i0: int, i1: int, ta: float, tb: float, P: IntArray, Tm: FloatArray, D: FloatArray,
    Jm: FloatArray, eptr: IntArray, counts: IntArray, p: FloatArray, z: FloatArray,
    peak: FloatArray, peak_time: FloatArray, first_zero: FloatArray, trough: FloatArray,
    ts: FloatArray,
    js: int, sample_max: FloatArray, snap_rows: IntArray | None,
    snapshots: FloatArray | None, track: bool,
) -> None:
    """Integrate rows ``i0:i1`` over one chunk, updating the per-point arrays in place."""
    B = i1 - i0
    W = int(counts.max(initial=0)) + 2
    T = np.full((B, W), tb)
    T[:, 0] = ta
    Dm = np.zeros((B, W))
    jumps = bool(Jm.size) and bool(np.any(Jm))
    Jx = np.zeros((B, W)) if jumps else None
    if P.size:
        row = P - i0
        col = np.arange(P.size) - (eptr[row] - eptr[0]) + 1
        T[row, col] = Tm
        Dm[row, col] = D
        if Jx is not None:
            Jx[row, col] = Jm
        # Time order within each row (events and padding; column 0 = ta stays first,
        # ties are zero-length stretches and their order does not matter).
        mid = np.argsort(T[:, 1:-1], axis=1) + 1
        T[:, 1:-1] = np.take_along_axis(T, mid, axis=1)
        Dm[:, 1:-1] = np.take_along_axis(Dm, mid, axis=1)
        if Jx is not None:
            Jx[:, 1:-1] = np.take_along_axis(Jx, mid, axis=1)
    rate = p[:, None] + np.cumsum(Dm, axis=1)  # rate on the stretch after each column
    x = rate[:, :-1] * np.diff(T, axis=1)
    if Jx is not None:
        x += Jx[:, :-1]
    S = np.cumsum(x, axis=1)
    z0 = z[i0:i1]
    m = np.minimum(np.minimum.accumulate(S, axis=1), -z0[:, None])
    zpre = np.empty((B, W))
    zpre[:, 0] = z0
    zpre[:, 1:] = S - m
    zpost = zpre if Jx is None else zpre + Jx
    # The clamped field is max(0, linear) between columns, so its maximum over the chunk
    # is at a column (just after a deposit, or at an event).
    k = np.argmax(zpost, axis=1)
    r_idx = np.arange(B)
    pk = zpost[r_idx, k]
    better = pk > peak[i0:i1]
    peak[i0:i1] = np.where(better, pk, peak[i0:i1])
    peak_time[i0:i1] = np.where(better, T[r_idx, k], peak_time[i0:i1])
    # First time the field is 0: inside the first stretch whose end value is 0.
    fz = first_zero[i0:i1]
    todo = ~np.isfinite(fz) if track else np.zeros(0, dtype=bool)
    if np.any(todo):
        hit = zpre[:, 1:] == 0
        has = todo & hit.any(axis=1)
        n = np.argmax(hit, axis=1)
        zs = zpost[r_idx, n]
        rs = rate[r_idx, n]
        tz = np.where(zs == 0, T[r_idx, n], T[r_idx, n] + zs / np.where(rs < 0, -rs, 1.0))
        first_zero[i0:i1] = np.where(has, tz, fz)
    z[i0:i1] = zpre[:, -1]
    # The minimum is at a column too (before any deposit there).
    if track:
        np.minimum(trough[i0:i1], zpre.min(axis=1), out=trough[i0:i1])
    if ts.size:
        nS = ts.size
        sl = slice(js, js + nS)
        snap_sel = None
        if snap_rows is not None and snapshots is not None:
            snap_sel = np.flatnonzero((snap_rows >= js) & (snap_rows < js + nS))
        rows = r_idx
        if snap_sel is None or snap_sel.size == 0:
            # Only rows that can hold the maximum at some sample need evaluating: a row
            # whose largest value in the chunk (pk) is below the smallest lower bound of
            # max_field over the chunk's samples cannot. The bound comes from the rows
            # already done and from the hottest rows of this block, evaluated first.
            hot = np.argsort(pk)[-min(B, 32):]
            zs_hot = _sample_rows(hot, T, zpost, rate, ts, W)
            sample_max[sl] = np.maximum(sample_max[sl], zs_hot.max(axis=0))
            rows = np.flatnonzero(pk >= sample_max[sl].min())
            rows = np.setdiff1d(rows, hot, assume_unique=True)
        if rows.size:
            zs_all = _sample_rows(rows, T, zpost, rate, ts, W)
            sample_max[sl] = np.maximum(sample_max[sl], zs_all.max(axis=0))
            if snap_sel is not None and snap_sel.size and snapshots is not None:
                assert snap_rows is not None
                snapshots[snap_sel, i0:i1] = zs_all[:, snap_rows[snap_sel] - js].T


def _sample_rows(
    rows: IntArray, T: FloatArray, zpost: FloatArray, rate: FloatArray, ts: FloatArray, W: int
) -> FloatArray:
    """Exact field of the given rows at the sample times ``ts``, shape (len(rows), S)."""
    # Last column at or before each sample: with b = #samples < T (non-decreasing along a
    # row), the columns at or before sample j are those with b <= j, so a per-row
    # histogram of b and its running sum give their count directly.
    nS = ts.size
    n = rows.size
    Tc = T[rows, :-1]
    b = np.searchsorted(ts, Tc, side="left")
    ri = np.arange(n)
    hist = np.bincount((ri[:, None] * (nS + 1) + b).ravel(), minlength=n * (nS + 1))
    cnt = np.cumsum(hist.reshape(n, nS + 1)[:, :nS], axis=1)
    pos = (ri[:, None] * (W - 1) + cnt - 1).ravel()
    zf = zpost[rows, :-1].ravel()[pos]
    rf = rate[rows, :-1].ravel()[pos]
    tf = Tc.ravel()[pos]
    out = np.maximum(0.0, zf + rf * (np.tile(ts, n) - tf)).reshape(n, nS)
    return np.asarray(out, dtype=np.float64)


def covered_intervals(
    arcs: ArcsLike, trajectory: Trajectory, t_start: float | None = None,
    t_end: float | None = None,
) -> tuple[IntArray, FloatArray, FloatArray]:
    """Exact time intervals during which a robot's footprint covers each point.

    Parameters
    ----------
    arcs : CoverageArcs
        The robot's coverage arcs.
    trajectory : Trajectory
        Its motion.
    t_start, t_end : float, optional
        Window (default: the whole trajectory); intervals are clipped to it.

    Returns
    -------
    point, entry, exit : ndarray, shape (M,)
        Point index and entry/exit times in seconds, sorted by point then entry.

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> from persimon.motion import SpeedProfile
    >>> arcs = NS(length=10.0, n_points=1, indptr=np.array([0, 1]),
    ...           start=np.array([9.0]), end=np.array([11.0]))   # across s = 0
    >>> tr = Trajectory.from_profile(SpeedProfile.constant(10.0, 1.0), 9.5, 20.0)
    >>> p, a, b = covered_intervals(arcs, tr)
    >>> a.tolist(), b.tolist()      # from the start, then each lap (the last one cut at 20 s)
    ([0.0, 9.5, 19.5], [1.5, 11.5, 20.0])
    """
    ta = trajectory.t0 if t_start is None else float(t_start)
    tb = trajectory.t_end if t_end is None else float(t_end)
    p, a, b, _ = coverage_intervals(arcs, trajectory, ta, tb)
    order = np.lexsort((a, p))
    return p[order], a[order], b[order]
