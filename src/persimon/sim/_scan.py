"""The exact integrator of one time chunk, point by point, compiled with numba.

The twin of :mod:`persimon.sim._events`' numpy path (``coverage_intervals`` + the
padded-matrix scan), fused: for each point in turn the chunk's footprint entries and exits
(the same inverse of ``s(t)``, bit for bit) and deposits go into a small buffer in time
order, and the Lindley recursion

    Z_{k+1} = max(0, Z_k + J_k + R_k Δ_k)

(``J_k`` a deposit at the start of stretch ``k``, ``R_k`` the net rate on it) is walked
once, the recursion whose closed form the matrix scan evaluates; only the rounding differs
(tested to 1e-12). Nothing of the size of the chunk's events is built, sorted or gathered,
so the work is the pass over each point's arcs, its events, and the sample times of the
points that can hold a sample maximum.

``numba`` is optional (the ``fast`` extra); without it :data:`HAVE_NUMBA` is False and the
simulator uses the numpy scan.
"""

from __future__ import annotations

import importlib.util
import os
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["HAVE_NUMBA", "FusedScan", "lap_window"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: numba is looked up, not imported: importing it (and loading the cached machine code) costs
#: a few tenths of a second, paid on the first simulation rather than on ``import persimon``.
HAVE_NUMBA = importlib.util.find_spec("numba") is not None


def _piece_time(
    q: float, i: int, t: Any, s: Any, v: Any, acc: Any, left: bool, k0: int, k1: int
) -> float:  # pragma: no cover
    """``Trajectory.time_at`` (``left``) / ``last_time_at`` of ``q`` on the knots ``k0:k1``.

    ``i`` is the insertion point of ``q`` in the knots' ``s`` (``searchsorted`` side left /
    right); the arithmetic is the trajectory's, so the times are the same bit for bit.
    """
    if i <= k0:
        return t[k0] if left else -np.inf
    if i >= k1:
        return np.inf if left else t[k1 - 1]
    k = i - 1
    if k > k1 - 2:
        k = k1 - 2
    # motion._pieces.time_to_cover: the stable root of v τ + a τ²/2 = d.
    d = q - s[k]
    if d < 0.0:
        d = 0.0
    disc = v[k] * v[k] + 2.0 * acc[k] * d
    if disc < 0.0:
        disc = 0.0
    den = v[k] + np.sqrt(disc)
    tau = 2.0 * d / den if den > 0 else 0.0
    span = t[k + 1] - t[k]
    if tau < 0.0:
        tau = 0.0
    if tau > span:
        tau = span
    return float(t[k] + tau)


def _fused_chunk(
    indptr: Any, a_all: Any, b_all: Any, a_off: Any, cons: Any, Ls: Any, t: Any, s: Any,
    v: Any, acc: Any, k_off: Any, s_lo: Any, s_hi: Any, lo: Any, hi: Any, dep_ptr: Any,
    dep_t: Any, dep_j: Any, ta: float, tb: float, p: Any, z: Any, peak: Any,
    peak_time: Any, first_zero: Any, trough: Any, track: bool, ts: Any, js: int,
    sample_max: Any, snap_cols: Any, snap_rows: Any, snapshots: Any, width: int,
    t_exact: float, i0: int, i1: int,
) -> int:  # pragma: no cover - compiled; the numpy twin is coverage_intervals + _block
    """Every point's events of ``[ta, tb]`` made and integrated point by point.

    Robot ``r``'s arcs of point ``i`` are ``a_off[r] + indptr[r, i] : a_off[r] +
    indptr[r, i + 1]``, its knots ``k_off[r]:k_off[r + 1]``, and the chunk's inverse
    ``s → t`` searches ``lo[r]:hi[r]``; the point's deposits are
    ``dep_ptr[i]:dep_ptr[i + 1]``. Its events (robot, arc, lap; entry before exit; then
    deposits) go into a buffer of ``width`` slots, ordered by time as they come (a stable
    insertion), so nothing chunk-sized is built, sorted or gathered. Then the Lindley walk
    over the columns ``ta``, events, ``tb`` and the samples, as in the module docstring.
    Only points ``i0:i1`` are done (threads take disjoint ranges, each with its own
    ``sample_max``). Returns the number of real footprint events.
    """
    R = Ls.size
    inv_L = 1.0 / Ls
    tt = np.empty(width)
    dd = np.empty(width)
    jj = np.empty(width)
    zc = np.empty(width + 2)
    rc = np.empty(width + 2)
    nS = ts.size
    all_rows = snap_cols.size > 0
    # Samples at or before t_exact (the run's start) are exact already: not a bound.
    j0 = 0
    while j0 < nS and ts[j0] <= t_exact:
        j0 += 1
    thresh = np.inf
    for j in range(j0, nS):
        thresh = min(thresh, sample_max[js + j])
    n_ev = 0
    for i in range(i0, i1):
        n = 0
        for r in range(R):
            L = Ls[r]
            k0 = k_off[r]
            k1 = k_off[r + 1]
            c = cons[r, i]
            for q in range(a_off[r] + indptr[r, i], a_off[r] + indptr[r, i + 1]):
                a = a_all[q]
                b = b_all[q]
                # A superset of the laps coverage_intervals takes (its slack is 1e-9): a
                # lap outside the chunk gives an empty interval, dropped below.
                kk = np.ceil((s_lo[r] - b) * inv_L[r] - 1e-6)
                k_max = np.floor((s_hi[r] - a) * inv_L[r] + 1e-6)
                low = lo[r]
                while kk <= k_max:
                    qa = a + kk * L
                    qb = b + kk * L
                    kk += 1.0
                    # searchsorted(s[lo:hi], qa, "left"), then (qb >= qa) "right" from there:
                    # the exit's insertion point is a few knots past the entry's. Same
                    # indices as _invert's, so the same times bit for bit.
                    u, w = low, hi[r]
                    while u < w:
                        m = (u + w) >> 1
                        if s[m] < qa:
                            u = m + 1
                        else:
                            w = m
                    ie = u
                    ix = ie
                    while ix < hi[r] and s[ix] <= qb:
                        ix += 1
                    low = ie  # the next lap's entry lies past this one
                    e_raw = _piece_time(qa, ie, t, s, v, acc, True, k0, k1)
                    x_raw = _piece_time(qb, ix, t, s, v, acc, False, k0, k1)
                    e = e_raw if e_raw > ta else ta
                    x = x_raw if x_raw < tb else tb
                    if not x > e:
                        continue
                    # Ends at a trajectory's first or last knot are clipping, not events.
                    if e_raw >= ta and e_raw > t[k0]:
                        n_ev += 1
                    if x_raw <= tb and x_raw < t[k1 - 1]:
                        n_ev += 1
                    for tv, dv in ((e, -c), (x, c)):
                        m = n
                        while m > 0 and tt[m - 1] > tv:
                            tt[m] = tt[m - 1]
                            dd[m] = dd[m - 1]
                            m -= 1
                        tt[m] = tv
                        dd[m] = dv
                        n += 1
        n_cov = n
        if dep_ptr[i + 1] > dep_ptr[i]:
            jj[:n] = 0.0
        for u in range(dep_ptr[i], dep_ptr[i + 1]):
            tv = dep_t[u]
            m = n
            while m > 0 and tt[m - 1] > tv:
                tt[m] = tt[m - 1]
                dd[m] = dd[m - 1]
                jj[m] = jj[m - 1]
                m -= 1
            tt[m] = tv
            dd[m] = 0.0
            jj[m] = dep_j[u]
            n += 1
        # The walk: value and rate just after each column (ta, the events, tb).
        zpre = z[i]
        rate = p[i]
        zpost = zpre
        tprev = ta
        pk = peak[i]
        pkt = peak_time[i]
        tro = trough[i]
        if zpre < tro:
            tro = zpre
        fz = first_zero[i]
        zc[0] = zpost
        rc[0] = rate
        chunk_peak = zpost
        for k in range(n + 1):
            tk = tt[k] if k < n else tb
            znew = zpost + rate * (tk - tprev)
            if znew < 0.0:
                znew = 0.0
            if track and znew == 0.0 and not np.isfinite(fz):
                fz = tprev if zpost == 0.0 else tprev + zpost / (-rate if rate < 0 else 1.0)
            zpre = znew
            if zpre < tro:
                tro = zpre
            if k < n:
                rate += dd[k]
                zpost = zpre + jj[k] if n > n_cov else zpre
            else:
                zpost = zpre
            if zpost > pk:
                pk = zpost
                pkt = tk
            if zpost > chunk_peak:
                chunk_peak = zpost
            tprev = tk
            zc[k + 1] = zpost
            rc[k + 1] = rate
        z[i] = zpre
        peak[i] = pk
        peak_time[i] = pkt
        trough[i] = tro
        first_zero[i] = fz
        # A row whose largest value over the chunk is below every sample's current maximum
        # cannot raise any of them (exact pruning); snapshot chunks evaluate every row.
        if nS == 0 or (not all_rows and chunk_peak < thresh):
            continue
        # Sample j uses the last column at or before it (columns 0..n; the final column tb
        # is reached only by a sample at tb itself, with the same value).
        c = 0
        raised = False
        for j in range(nS):
            sj = ts[j]
            while c < n and tt[c] <= sj:
                c += 1
            tc = ta if c == 0 else tt[c - 1]
            val = zc[c] + rc[c] * (sj - tc)
            if val < 0.0:
                val = 0.0
            if val > sample_max[js + j]:
                sample_max[js + j] = val
                raised = True
            if all_rows:
                for u in range(snap_cols.size):
                    if snap_cols[u] == j:
                        snapshots[snap_rows[u], i] = val
        if raised:
            thresh = np.inf
            for j in range(j0, nS):
                thresh = min(thresh, sample_max[js + j])
    return n_ev


@lru_cache(maxsize=1)
def _kernels() -> Any:
    """The compiled kernel (compiled once, cached on disk by numba)."""
    import numba  # optional and heavy: imported on first use

    global _piece_time  # the kernel calls it compiled (a call: inlined, it was slower)
    _piece_time = numba.njit(cache=True, nogil=True)(_piece_time)
    return numba.njit(cache=True, nogil=True)(_fused_chunk)


def lap_window(traj: Any, ta: float, tb: float) -> tuple[float, float]:
    """Arc lengths ``s(ta), s(tb)`` that bound the laps of a chunk (both event generators).

    The exact (piecewise-quadratic) positions: a chord could miss a lap near ``ta`` or ``tb``.
    """
    s_lo = float(traj.position(min(max(ta, traj.t0), traj.t_end)))
    s_hi = float(traj.position(min(max(tb, traj.t0), traj.t_end)))
    return s_lo, s_hi


class FusedScan:
    """The run's arcs and trajectories laid out once for :func:`_fused_chunk`.

    Concatenates every robot's arc ends and trajectory knots (the fixed setup of a run);
    :meth:`chunk` then makes and scans one time chunk's events point by point.
    """

    def __init__(self, arcs: Any, trajectories: Any, consumption: FloatArray) -> None:
        self.trajectories = tuple(trajectories)
        self.indptr = np.stack([np.asarray(a.indptr, dtype=np.int64) for a in arcs])
        self.a = np.concatenate([np.asarray(a.start, dtype=np.float64) for a in arcs])
        self.b = np.concatenate([np.asarray(a.end, dtype=np.float64) for a in arcs])
        sizes = [int(np.asarray(a.start).size) for a in arcs]
        self.a_off = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.int64)
        self.L = np.array([float(a.length) for a in arcs])
        trs = self.trajectories
        self.t = np.concatenate([tr.t for tr in trs])
        self.s = np.concatenate([tr.s for tr in trs])
        self.v = np.concatenate([tr.v for tr in trs])
        self.acc = np.concatenate([tr.a for tr in trs])
        self.k_off = np.concatenate(([0], np.cumsum([tr.t.size for tr in trs]))).astype(np.int64)
        self.cons = np.ascontiguousarray(consumption, dtype=np.float64)
        self.no_deposits = np.zeros(int(self.indptr.shape[1]), dtype=np.int64)
        self.most_arcs = np.array([int(np.diff(np.asarray(a.indptr)).max(initial=0))
                                   for a in arcs])

    def chunk(
        self, ta: float, tb: float, p: FloatArray, z: FloatArray, peak: FloatArray,
        peak_time: FloatArray, first_zero: FloatArray, trough: FloatArray, track: bool,
        ts: FloatArray, js: int, sample_max: FloatArray, snap_rows: IntArray | None,
        snapshots: FloatArray | None,
        deposits: tuple[IntArray, FloatArray, FloatArray] | None = None,
        t_exact: float = -np.inf,
    ) -> int:
        """Integrate ``[ta, tb]`` in place; the number of real footprint events in it.

        ``ts`` are the chunk's sample times (global indices ``js..``), ``snap_rows`` the
        global sample indices of the rows of ``snapshots``; ``deposits`` the chunk's
        ``(point, time, size)``; ``sample_max`` at samples ``<= t_exact`` is final already
        (it is no bound for skipping points).
        """
        fused = _kernels()
        R = self.L.size
        s_lo, s_hi = np.empty(R), np.empty(R)
        lo, hi = np.empty(R, dtype=np.int64), np.empty(R, dtype=np.int64)
        for r, tr in enumerate(self.trajectories):
            s_lo[r], s_hi[r] = lap_window(tr, ta, tb)
            # Every query of the chunk lies in [s_lo − L, s_hi + L] (an arc is at most one
            # lap, and the lap window's slack is 1e-9 L): its insertion point is in [lo, hi].
            slack = self.L[r] * (1.0 + 1e-6) + 1.0
            k0 = int(self.k_off[r])
            lo[r] = k0 + max(int(np.searchsorted(tr.s, s_lo[r] - slack, side="left")) - 1, 0)
            hi[r] = k0 + min(int(np.searchsorted(tr.s, s_hi[r] + slack, side="right")) + 1,
                             tr.s.size)
        cols, sel, out = _snap_columns(snap_rows, snapshots, js, ts.size)
        # A point has at most (its arcs) x (laps in the window + 1) intervals per robot.
        laps = np.floor((s_hi - s_lo) / self.L) + 2.0
        width = 2 * int(np.sum(self.most_arcs * laps)) + 2
        if deposits is None or deposits[0].size == 0:
            dep_ptr, dep_t, dep_j = self.no_deposits, np.zeros(0), np.zeros(0)
        else:
            d_p, d_t, d_s = deposits
            order = np.argsort(d_p, kind="stable")  # time order kept within a point
            counts = np.bincount(d_p, minlength=p.size)
            dep_ptr = np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
            dep_t, dep_j = d_t[order], d_s[order]
            width += int(counts.max())
        args = (
            self.indptr, self.a, self.b, self.a_off, self.cons, self.L, self.t, self.s, self.v,
            self.acc, self.k_off, s_lo, s_hi, lo, hi, dep_ptr, dep_t, dep_j, float(ta),
            float(tb), p, z, peak, peak_time, first_zero, trough, bool(track), ts, int(js),
        )
        rest = (cols, sel, out, width, float(t_exact))
        N = p.size
        n_threads = _threads(N)
        if n_threads == 1:
            return int(fused(*args, sample_max, *rest, 0, N))
        # The kernel releases the GIL: threads on disjoint point ranges, each raising its own
        # copy of the sample maxima (the maximum of maxima is the same, whatever the order).
        cuts = np.linspace(0, N, n_threads + 1).astype(np.int64)
        maxima = [sample_max.copy() for _ in range(n_threads)]
        with ThreadPoolExecutor(n_threads) as pool:
            n_ev = list(pool.map(
                lambda k: fused(*args, maxima[k], *rest, int(cuts[k]), int(cuts[k + 1])),
                range(n_threads)))
        np.max(maxima, axis=0, out=sample_max)
        return int(sum(n_ev))


#: Points from which a chunk is split between threads (one per CPU, at most
#: :data:`MAX_THREADS`); below, starting threads costs more than it saves.
THREAD_MIN_POINTS = 100_000
MAX_THREADS = 2


def _threads(n_points: int) -> int:
    if n_points < THREAD_MIN_POINTS:
        return 1
    return max(1, min(MAX_THREADS, os.cpu_count() or 1, n_points // (THREAD_MIN_POINTS // 2)))


def _snap_columns(
    snap_rows: IntArray | None, snapshots: FloatArray | None, js: int, nS: int
) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray]:
    """Chunk-local sample columns and global snapshot rows of the chunk's snapshots."""
    if snap_rows is not None and snapshots is not None:
        sel = np.flatnonzero((snap_rows >= js) & (snap_rows < js + nS)).astype(np.int64)
        return (snap_rows[sel] - js).astype(np.int64), sel, snapshots
    empty = np.zeros(0, dtype=np.int64)
    return empty, empty, np.zeros((0, 0))
