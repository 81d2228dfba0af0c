"""Array kernels of constant-acceleration motion shared by trajectories and profiles.

A piece of motion with constant acceleration ``a`` from speed ``v0`` has ``v² = v0² + 2 a x``
after distance ``x``: ``v²`` is *linear in arc length*. So editing a motion (a ramp from rest,
braking to a stop) is a lower envelope of lines in the ``(s, v²)`` plane, and the time over
a piece is ``2 Δs / (v0 + v1)`` whatever the acceleration.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from persimon._arrays import unique
from persimon.errors import InputError
from persimon.motion._drivable import DrivableProfile

__all__ = [
    "brake_and_wait",
    "insert_knots",
    "periodic_knots",
    "ramp_from_rest",
    "time_to_cover",
]

FloatArray = NDArray[np.float64]
Knots = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def time_to_cover(d: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
    """Smallest ``τ >= 0`` with ``v τ + a τ² / 2 = d`` (``d >= 0``), in the stable form.

    ``τ = 2 d / (v + sqrt(v² + 2 a d))`` avoids the cancellation of ``(-v + sqrt(...)) / a``
    when ``a`` is small and is exact for ``a = 0``; the discriminant is clamped at 0 for
    queries rounding past the top of a braking piece.

    >>> float(time_to_cover(np.array(2.0), np.array(0.0), np.array(1.0)))   # 2 = τ²/2
    2.0
    """
    d = np.maximum(d, 0.0)
    root = np.sqrt(np.maximum(v * v + 2.0 * a * d, 0.0))
    den = v + root
    out = np.divide(2.0 * d, den, out=np.zeros(np.broadcast(d, den).shape), where=den > 0)
    return np.asarray(out, dtype=np.float64)


def insert_knots(
    t: FloatArray, s: FloatArray, v: FloatArray, a: FloatArray, times: FloatArray
) -> Knots:
    """The same motion with extra knots at ``times`` (inside ``[t0, t_end]``; existing kept)."""
    new = unique(np.asarray(times, dtype=np.float64))
    new = new[(new > t[0]) & (new < t[-1]) & ~np.isin(new, t)]
    if new.size == 0:
        return t, s, v, a
    k = np.searchsorted(t, new, side="right") - 1
    tau = new - t[k]
    sn = np.clip(s[k] + tau * (v[k] + 0.5 * a[k] * tau), s[k], s[k + 1])
    vn = np.maximum(v[k] + a[k] * tau, 0.0)
    at = np.searchsorted(t, new)
    return (
        np.insert(t, at, new),
        np.insert(s, at, sn),
        np.insert(v, at, vn),
        np.insert(a, at, a[k]),
    )


def periodic_knots(d: DrivableProfile, start: float, duration: float, t0: float = 0.0) -> Knots:
    """Knots of the periodic motion from ``start`` at time ``t0`` for ``duration`` s.

    Knot times are taken from the profile's own cumulative times (lap ``k`` reaches knot ``j``
    at ``k T + cum_j``), not accumulated sums, so they stay exact over many laps. Knots that
    coincide with an end (or each other) after the shift by ``t0`` are merged.
    """
    L, T = d.length, d.period
    knots = d.knots
    cum = d.cumulative_times
    N = d.e0.size
    lap0, rest0 = d.reduce(start)
    p0 = int(d.piece_index(rest0))
    tau0 = float(lap0 * T + d.time_to(rest0))
    tau1 = tau0 + duration
    k_lo = int(np.floor(tau0 / T)) - 1
    k_hi = int(np.floor(tau1 / T)) + 1
    laps = np.arange(k_lo, k_hi + 1, dtype=np.float64)
    times = (laps[:, None] * T + cum[None, :N]).ravel()
    arcs = (laps[:, None] * L + knots[None, :N]).ravel()
    pieces = np.tile(np.arange(N), laps.size)
    s_end = float(d.position_after(duration, start))
    # A boundary at the start to rounding of the unwrapped arc lengths (lap·L + knot against
    # an unwrapped start many laps on): the motion leaves it on the later piece, whichever
    # side of it ``reduce`` put the start.
    tol_s = 8.0 * np.finfo(np.float64).eps * max(L, abs(start))
    near = np.abs(arcs - start) <= tol_s
    # Boundaries strictly between the two ends, chosen by arc length (exact); their times
    # may round to or past an end, which the merging below absorbs.
    inside = ((arcs > start) & (arcs < s_end)) | near
    times, arcs, pieces = times[inside], arcs[inside], pieces[inside]
    near = near[inside]
    t_end = float(t0) + duration
    t_in = np.clip(float(t0) + (times - tau0), float(t0), t_end)
    t_in[near] = float(t0)
    v_start = float(d.speed_at(rest0))
    a_start = float(d.accel[p0])
    at_start = t_in <= float(t0)
    if np.any(at_start):
        # A boundary at the start (to rounding): the motion leaves it on the later piece.
        last = int(np.flatnonzero(at_start)[-1])
        v_start, a_start = float(np.sqrt(d.e0[pieces[last]])), float(d.accel[pieces[last]])
    keep_b = ~at_start & (t_in < t_end)
    t_in, arcs, pieces = t_in[keep_b], arcs[keep_b], pieces[keep_b]
    # Equal interior times: the later knot carries the motion on.
    later = np.concatenate((np.diff(t_in) > 0, [True]))[: t_in.size]
    t_in, arcs, pieces = t_in[later], arcs[later], pieces[later]
    t_all = np.concatenate(([float(t0)], t_in, [t_end]))
    s_all = np.concatenate(([start], arcs, [s_end]))
    v_all = np.concatenate(([v_start], np.sqrt(d.e0[pieces]), [0.0]))
    a_all = np.concatenate(([a_start], d.accel[pieces], [0.0]))
    s_all = np.maximum.accumulate(s_all)
    dt = t_all[-1] - t_all[-2]
    v_all[-1] = max(v_all[-2] + a_all[-2] * dt, 0.0)
    return t_all, s_all, v_all, a_all


def ramp_from_rest(d: DrivableProfile, start: float) -> Knots | None:
    """Knots (time from 0) from rest at ``start`` until the motion meets ``v_d``.

    The speed is ``min(v_d(s), sqrt(2 ∫ a_max))``: full acceleration until the periodic
    envelope is reached, which then bounds it for good (``v_d²`` rises no faster than
    ``2 a_max``). ``None`` when the start cell has no acceleration limit (instant start).
    """
    aa = np.asarray(d.max_accel, dtype=np.float64)
    N, L = d.e0.size, d.length
    p = int(d.piece_index(start))
    if not np.isfinite(aa[d.cell[p]]):
        return None
    lap = np.floor(start / L) * L
    x = start - lap - d.knots[p]
    ts, ss, vs, as_ = [0.0], [float(start)], [0.0], []
    er = 0.0  # v² of the ramp from rest at the current position
    pos = float(start)
    # A bound on the distance to the meeting point: the ramp gains at least 2 min(a) per m.
    limit = pos + float(np.max(d.e0) / (2.0 * np.min(aa))) + 2.0 * L
    while pos < limit:
        x1 = d.knots[p + 1] - d.knots[p]
        ed0 = d.e0[p] + 2.0 * d.accel[p] * x
        slope_r = 2.0 * aa[d.cell[p]] if np.isfinite(aa[d.cell[p]]) else np.inf
        slope_d = 2.0 * d.accel[p]
        seg_end = lap + d.knots[p + 1]
        if er >= ed0:
            break
        # Ramp line er + slope_r (u - x) meets v_d line ed0 + slope_d (u - x) at u - x = cross.
        cross = (ed0 - er) / (slope_r - slope_d) if slope_r > slope_d else np.inf
        step = min(cross, x1 - x)
        e_next = er + slope_r * step if np.isfinite(slope_r) else ed0
        e_next = min(e_next, ed0 + slope_d * step)
        v0, v1 = np.sqrt(er), np.sqrt(e_next)
        if step > 0:
            dt = 2.0 * step / (v0 + v1)
            ts.append(ts[-1] + dt)
            ss.append(pos + step if cross < x1 - x else float(seg_end))
            vs.append(float(v1))
            as_.append(float((v1 - v0) / dt))
        pos = ss[-1]
        er = e_next
        if cross <= x1 - x:
            break
        p += 1
        x = 0.0
        if p == N:
            p, lap = 0, lap + L
    as_.append(0.0)
    t, s, v, a = (np.asarray(c, dtype=np.float64) for c in (ts, ss, vs, as_))
    if t.size < 2:
        return None
    return t, s, v, _fix_accel(t, s, v, a)


def _fix_accel(t: FloatArray, s: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
    """Accelerations that make both knot relations hold: ``a = 2 (Δs - v Δt) / Δt²``.

    With ``Δt = 2 Δs / (v0 + v1)`` this equals ``(v1 - v0) / Δt`` in exact arithmetic;
    taking it from the position relation keeps ``s_{k+1} = s_k + v Δ + a Δ²/2`` to rounding.
    """
    dt = np.diff(t)
    out = a.copy()
    out[:-1] = 2.0 * (np.diff(s) - v[:-1] * dt) / (dt * dt)
    return out


def brake_and_wait(
    t: FloatArray,
    s: FloatArray,
    v: FloatArray,
    a: FloatArray,
    q: float,
    dwell: float,
    dec: float,
    acc: float,
    *,
    index: int = 0,
) -> Knots:
    """Insert a stop at arc length ``q``: brake at ``dec``, wait ``dwell`` s, re-accelerate.

    In the ``(s, v²)`` plane the new motion is ``min(E(s), 2 dec (q - s))`` before ``q`` and
    ``min(E(s), 2 acc (s - q))`` after it; only pieces inside the two ramps change, and
    every later knot is delayed by the time lost (ramps plus ``dwell``).
    """
    K = t.size
    dt = np.diff(t)
    ds = np.diff(s)
    e0 = v[:-1] ** 2
    e1 = np.maximum(v[:-1] + a[:-1] * dt, 0.0) ** 2
    top = float(max(np.max(v), np.max(np.sqrt(e1)))) ** 2
    lo = q - top / (2.0 * dec) if np.isfinite(dec) else q
    hi = q + top / (2.0 * acc) if np.isfinite(acc) else q
    if q < s[0] or q > s[-1]:
        msg = f"stops[{index}] at s = {q} m lies outside the trajectory [{s[0]}, {s[-1]}] m"
        raise InputError(msg)
    cap0 = 2.0 * dec * (q - s[0]) if np.isfinite(dec) else np.inf
    if cap0 < e0[0] * (1.0 - 1e-9) - 1e-12:
        msg = (
            f"stops[{index}] at s = {q} m is closer than the braking distance "
            f"{e0[0] / (2.0 * dec):.6g} m from the trajectory start at s = {s[0]} m"
        )
        raise InputError(msg)
    rows: list[tuple[float, float, float, float]] = []  # (t, s, v, a) of new knots
    delay = 0.0
    stopped = False
    for k in range(K - 1):
        if s[k + 1] < lo or s[k] > hi or ds[k] == 0.0:
            if not stopped and ds[k] == 0.0 and s[k] == q:
                stopped = True
                rows.append((t[k] + delay, s[k], 0.0, 0.0))
                delay += dwell
                rows.append((t[k] + delay, s[k], v[k], a[k]))
                continue
            rows.append((t[k] + delay, s[k], v[k], a[k]))
            continue
        # Lines in (s, v²) on this piece: the motion, and the two ramp caps around q.
        lines = [(e0[k] - (e1[k] - e0[k]) / ds[k] * s[k], (e1[k] - e0[k]) / ds[k])]
        cuts = {float(s[k]), float(s[k + 1])}
        if s[k] < q < s[k + 1]:
            cuts.add(q)
        sub = sorted(cuts)
        t_here = t[k] + delay
        t_orig_end = t[k + 1]
        for u0, u1 in itertools.pairwise(sub):
            caps = list(lines)
            if u1 <= q and np.isfinite(dec):
                caps.append((2.0 * dec * q, -2.0 * dec))
            if u0 >= q and np.isfinite(acc):
                caps.append((-2.0 * acc * q, 2.0 * acc))
            for w0, w1, ln in _envelope(caps, u0, u1):
                f0 = max(ln[0] + ln[1] * w0, 0.0)
                f1 = max(ln[0] + ln[1] * w1, 0.0)
                v0, v1 = float(np.sqrt(f0)), float(np.sqrt(f1))
                if w0 == q and not stopped:
                    stopped = True
                    rows.append((t_here, w0, 0.0, 0.0))
                    t_here += dwell
                step = 2.0 * (w1 - w0) / (v0 + v1)
                rows.append((t_here, w0, v0, (v1 - v0) / step))
                t_here += step
        delay = t_here - t_orig_end
    if not stopped:
        # The stop lies at the very end of the trajectory.
        rows.append((t[-1] + delay, s[-1], 0.0, 0.0))
        delay += dwell
    last = rows[-1]
    v_end = max(last[2] + last[3] * (t[-1] + delay - last[0]), 0.0)
    rows.append((t[-1] + delay, s[-1], v_end, 0.0))
    arr = np.asarray(rows, dtype=np.float64)
    keep = np.concatenate((np.diff(arr[:, 0]) > 0, [True]))
    keep[-1] = True
    arr = arr[keep]
    tt, ss, vv, aa = arr[:, 0], np.maximum.accumulate(arr[:, 1]), arr[:, 2], arr[:, 3]
    return tt, ss, vv, _fix_accel(tt, ss, vv, aa)


def _envelope(
    lines: list[tuple[float, float]], u0: float, u1: float
) -> list[tuple[float, float, tuple[float, float]]]:
    """Pieces ``(w0, w1, line)`` of ``min_i (c_i + m_i u)`` on ``[u0, u1]``."""
    cuts = {u0, u1}
    for i in range(len(lines)):
        for k in range(i + 1, len(lines)):
            (ci, mi), (ck, mk) = lines[i], lines[k]
            if mi != mk:
                u = (ck - ci) / (mi - mk)
                if u0 < u < u1:
                    cuts.add(float(u))
    xs = sorted(cuts)
    out: list[tuple[float, float, tuple[float, float]]] = []
    for w0, w1 in itertools.pairwise(xs):
        um = 0.5 * (w0 + w1)
        best = min(lines, key=lambda ln: ln[0] + ln[1] * um)
        if out and out[-1][2] == best:
            out[-1] = (out[-1][0], w1, best)
        else:
            out.append((w0, w1, best))
    return out
