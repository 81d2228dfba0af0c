"""The per-point Lindley scan of one time chunk, compiled with numba when it is installed.

Same arithmetic as the padded-matrix scan of :mod:`persimon.sim._events` (the numpy
fallback), one point at a time: the events of a point are ordered by time and walked once,

    Z_{k+1} = max(0, Z_k + J_k + R_k Δ_k)

(``J_k`` a deposit at the start of stretch ``k``, ``R_k`` the net rate on it), which is the
recursion whose closed form the matrix scan evaluates; only the rounding differs (tested to
1e-12). No (points x events) matrix is built, so the work is one pass over the events plus
the sample times of the rows that can hold a sample maximum.

``numba`` is optional (the ``fast`` extra); without it :data:`HAVE_NUMBA` is False and the
simulator uses the numpy scan.
"""

from __future__ import annotations

import importlib.util
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["HAVE_NUMBA", "chunk_events", "lap_window", "scan_chunk"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: numba is looked up, not imported: importing it (and loading the cached machine code) costs
#: a few tenths of a second, paid on the first simulation rather than on ``import persimon``.
HAVE_NUMBA = importlib.util.find_spec("numba") is not None


def _scan_chunk(
    P: Any, Tm: Any, D: Any, Jm: Any, N: int, ta: float, tb: float, p: Any, z: Any,
    peak: Any, peak_time: Any, first_zero: Any, trough: Any, track: bool, ts: Any, js: int,
    sample_max: Any, snap_cols: Any, snap_rows: Any, snapshots: Any,
) -> None:  # pragma: no cover - compiled; the numpy twin is _events._block
    M = P.size
    counts = np.zeros(N + 1, dtype=np.int64)
    for e in range(M):
        counts[P[e] + 1] += 1
    for i in range(N):
        counts[i + 1] += counts[i]
    order = np.empty(M, dtype=np.int64)
    fill = counts[:N].copy()
    for e in range(M):
        q = P[e]
        order[fill[q]] = e
        fill[q] += 1
    width = 0
    for i in range(N):
        w = counts[i + 1] - counts[i]
        if w > width:
            width = w
    width += 2
    tt = np.empty(width)
    dd = np.empty(width)
    jj = np.empty(width)
    zc = np.empty(width)
    rc = np.empty(width)
    nS = ts.size
    all_rows = snap_cols.size > 0
    thresh = np.inf
    if nS > 0:
        thresh = sample_max[js]
        for j in range(1, nS):
            thresh = min(thresh, sample_max[js + j])
    has_j = Jm.size > 0
    for i in range(N):
        a = counts[i]
        n = counts[i + 1] - a
        # Gather this point's events and order them by time (insertion sort: ~24 per chunk).
        for k in range(n):
            e = order[a + k]
            t = Tm[e]
            d = D[e]
            jv = Jm[e] if has_j else 0.0
            m = k
            while m > 0 and tt[m - 1] > t:
                tt[m] = tt[m - 1]
                dd[m] = dd[m - 1]
                jj[m] = jj[m - 1]
                m -= 1
            tt[m] = t
            dd[m] = d
            jj[m] = jv
        # Columns: ta, the events, tb (as in the matrix scan: rate and value after each).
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
        tcol0 = ta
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
                zpost = zpre + jj[k]
            else:
                zpost = zpre
            if zpost > pk:
                pk = zpost
                pkt = tk
            tprev = tk
            zc[k + 1] = zpost
            rc[k + 1] = rate
        z[i] = zpre
        # A row whose largest value over the chunk is below every sample's current maximum
        # cannot raise any of them (exact pruning); snapshot chunks evaluate every row.
        chunk_peak = zc[0]
        for k in range(1, n + 2):
            if zc[k] > chunk_peak:
                chunk_peak = zc[k]
        peak[i] = pk
        peak_time[i] = pkt
        trough[i] = tro
        first_zero[i] = fz
        if nS == 0 or (not all_rows and chunk_peak < thresh):
            continue
        # Sample j uses the last column at or before it (columns 0..n; the final column tb is
        # reached only by a sample at tb itself, with the same value).
        c = 0
        raised = False
        for j in range(nS):
            s = ts[j]
            while c < n and tt[c] <= s:
                c += 1
            tc = tcol0 if c == 0 else tt[c - 1]
            v = zc[c] + rc[c] * (s - tc)
            if v < 0.0:
                v = 0.0
            if v > sample_max[js + j]:
                sample_max[js + j] = v
                raised = True
            if all_rows:
                for u in range(snap_cols.size):
                    if snap_cols[u] == j:
                        snapshots[snap_rows[u], i] = v
        if raised:
            thresh = sample_max[js]
            for j in range(1, nS):
                thresh = min(thresh, sample_max[js + j])


def _invert(
    q: float, t: Any, s: Any, v: Any, acc: Any, left: bool, lo: int, hi: int
) -> float:  # pragma: no cover
    """``Trajectory.time_at`` (``left``) / ``last_time_at`` for one query, same arithmetic.

    The insertion point is known to lie in ``[lo, hi]`` (the chunk's stretch of knots), so
    the bisection runs on that stretch only.
    """
    K = t.size
    sub = s[lo:hi]
    if left:
        i = lo + np.searchsorted(sub, q, side="left")
    else:
        i = lo + np.searchsorted(sub, q, side="right")
    if i <= 0:
        return t[0] if left else -np.inf
    if i >= K:
        return np.inf if left else t[K - 1]
    k = i - 1
    if k > K - 2:
        k = K - 2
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


def _cover_chunk(
    a: Any, b: Any, pt: Any, cons: Any, L: float, t: Any, s: Any, v: Any, acc: Any,
    ta: float, tb: float, s_lo: float, s_hi: float, lo: int, hi: int, P: Any, Tm: Any, D: Any,
    off: int,
) -> Any:  # pragma: no cover - compiled; the numpy twin is _events.coverage_intervals
    """Entry and exit events of one robot in ``[ta, tb]`` written from ``off`` on.

    Returns ``(new offset, real footprint events)``; with ``P`` empty only counts the slots.
    """
    count_only = P.size == 0
    o = off
    n_ev = 0
    for r in range(a.size):
        k_min = np.ceil((s_lo - b[r]) / L - 1e-9)
        k_max = np.floor((s_hi - a[r]) / L + 1e-9)
        kk = k_min
        while kk <= k_max:
            if count_only:
                o += 2
                kk += 1.0
                continue
            e_raw = _invert(a[r] + kk * L, t, s, v, acc, True, lo, hi)
            x_raw = _invert(b[r] + kk * L, t, s, v, acc, False, lo, hi)
            kk += 1.0
            e = e_raw if e_raw > ta else ta
            x = x_raw if x_raw < tb else tb
            if not x > e:
                continue
            # Ends at the trajectory's first or last knot are clipping, not footprint events.
            if e_raw >= ta and e_raw > t[0]:
                n_ev += 1
            if x_raw <= tb and x_raw < t[t.size - 1]:
                n_ev += 1
            c = cons[pt[r]]
            P[o] = pt[r]
            Tm[o] = e
            D[o] = -c
            P[o + 1] = pt[r]
            Tm[o + 1] = x
            D[o + 1] = c
            o += 2
    return o, n_ev


@lru_cache(maxsize=1)
def _kernels() -> tuple[Any, Any]:
    """The compiled scan and event kernels (compiled once, cached on disk by numba)."""
    import numba  # optional and heavy: imported on first use

    global _invert  # the kernels call the compiled inverse
    _invert = numba.njit(cache=True, nogil=True, inline="always")(_invert)
    scan = numba.njit(cache=True, nogil=True)(_scan_chunk)
    cover = numba.njit(cache=True, nogil=True)(_cover_chunk)
    return scan, cover


def lap_window(traj: Any, ta: float, tb: float) -> tuple[float, float]:
    """Arc lengths ``s(ta), s(tb)`` that bound the laps of a chunk (both event generators).

    The exact (piecewise-quadratic) positions: a chord could miss a lap near ``ta`` or ``tb``.
    """
    s_lo = float(traj.position(min(max(ta, traj.t0), traj.t_end)))
    s_hi = float(traj.position(min(max(tb, traj.t0), traj.t_end)))
    return s_lo, s_hi


def chunk_events(
    arcs: Any, trajectories: Any, consumption: FloatArray, points: Any, ta: float, tb: float
) -> tuple[IntArray, FloatArray, FloatArray, int]:
    """All robots' coverage events in ``[ta, tb]``: point, time, rate change; real events.

    The compiled twin of :func:`persimon.sim._events.coverage_intervals` (same lap window,
    same inverse of ``s(t)``, same clipping), writing entries (``−c``) and exits (``+c``)
    straight into one array per chunk.
    """
    _, cover = _kernels()
    jobs = []
    total = 0
    empty_i = np.zeros(0, dtype=np.int64)
    empty_f = np.zeros(0)
    for r, (ar, tr) in enumerate(zip(arcs, trajectories, strict=True)):
        s_lo, s_hi = lap_window(tr, ta, tb)
        L = float(ar.length)
        # Every query of the chunk lies in [s_lo − L, s_hi + L] (an arc is at most one lap, and
        # the lap window's slack is 1e-9 L): its insertion point is inside [lo, hi].
        slack = L * (1.0 + 1e-6) + 1.0
        lo = max(int(np.searchsorted(tr.s, s_lo - slack, side="left")) - 1, 0)
        hi = min(int(np.searchsorted(tr.s, s_hi + slack, side="right")) + 1, tr.s.size)
        args = (
            np.asarray(ar.start, dtype=np.float64), np.asarray(ar.end, dtype=np.float64),
            np.asarray(points[r], dtype=np.int64), consumption[r], L,
            tr.t, tr.s, tr.v, tr.a, float(ta), float(tb), s_lo, s_hi, lo, hi,
        )
        n_slots, _ = cover(*args, empty_i, empty_f, empty_f, 0)
        jobs.append(args)
        total += int(n_slots)
    P = np.empty(total, dtype=np.int64)
    Tm = np.empty(total)
    D = np.empty(total)
    o = 0
    n_ev = 0
    for args in jobs:
        o, n = cover(*args, P, Tm, D, o)
        n_ev += int(n)
    return P[:o], Tm[:o], D[:o], n_ev


def scan_chunk(
    P: IntArray, Tm: FloatArray, D: FloatArray, Jm: FloatArray | None, ta: float, tb: float,
    p: FloatArray, z: FloatArray, peak: FloatArray, peak_time: FloatArray,
    first_zero: FloatArray, trough: FloatArray, track: bool, ts: FloatArray, js: int,
    sample_max: FloatArray, snap_rows: IntArray | None, snapshots: FloatArray | None,
) -> None:
    """Integrate every point over ``[ta, tb]`` from its events, updating the arrays in place.

    ``P, Tm, D, Jm`` (M,): point, time, rate change and deposit of each event (any order);
    ``ts`` the chunk's sample times (global indices ``js..``); ``snap_rows`` the rows of
    ``snapshots`` (global sample indices) to fill. Requires numba (:data:`HAVE_NUMBA`).
    """
    scan, _ = _kernels()
    nS = ts.size
    if snap_rows is not None and snapshots is not None:
        sel = np.flatnonzero((snap_rows >= js) & (snap_rows < js + nS))
        cols = (snap_rows[sel] - js).astype(np.int64)
        out = snapshots
    else:
        sel = np.zeros(0, dtype=np.int64)
        cols = sel
        out = np.zeros((0, 0))
    scan(
        np.asarray(P, dtype=np.int64), Tm, D, np.zeros(0) if Jm is None else Jm, int(p.size),
        float(ta), float(tb), p, z, peak, peak_time, first_zero, trough, bool(track), ts,
        int(js), sample_max, cols, sel.astype(np.int64), out,
    )
