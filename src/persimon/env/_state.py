"""The exact motion and field state behind the environments (no gym types here).

Each call to :meth:`World.advance` moves every robot at a constant speed per stretch and
integrates the field exactly over the whole interval with the event-driven integrator of
:mod:`persimon.sim` (the carried-over field is the initial field of the interval), so
splitting a run into intervals changes nothing but rounding.

A stretch ends where a robot crosses a *speed-limit breakpoint* (its speed is clipped again to
the new piece's limits and the interval goes on) or reaches one of its *decision points* (the
interval ends early there, so a policy whose speed depends on position, such as the LP
controller, is consulted exactly at its cell boundaries).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon.env._supervise import RELEASE, REQUEST, OnlineSupervisor
from persimon.errors import InputError
from persimon.motion import Trajectory
from persimon.sim._events import DepositSource, integrate
from persimon.sim._simulate import field_inputs

__all__ = ["Interval", "World"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Interval:
    """What one call of :meth:`World.advance` did.

    Attributes
    ----------
    t_start, t_end : float
        The interval in seconds.
    peak : ndarray, shape (N,)
        Maximum of the field at each point over the interval (exact).
    speed : ndarray, shape (R,)
        The speed each robot drove on its last stretch, m/s (after clipping).
    """

    t_start: float
    t_end: float
    peak: FloatArray
    speed: FloatArray


class World:
    """Robots on their closed paths and the exact field, advanced interval by interval."""

    def __init__(
        self,
        scenario: object,
        *,
        decision_points: Mapping[str, ArrayLike] | None = None,
        initial_field: ArrayLike = 0.0,
        true_production: ArrayLike | None = None,
        random_production: float | None = None,
        zones: Sequence[Any] | None = None,
    ) -> None:
        robots = scenario.robots  # type: ignore[attr-defined]
        self.scenario = scenario
        self.names: tuple[str, ...] = tuple(str(r.name) for r in robots)
        self.lengths = np.array([float(r.length) for r in robots])
        self.limits = tuple(r.speed for r in robots)
        self.starts = np.array([float(r.start) for r in robots])
        self.arcs = tuple(scenario.coverage())  # type: ignore[attr-defined]
        self.consumption = np.stack([np.asarray(r.consumption, dtype=np.float64) for r in robots])
        N = int(scenario.n_points)  # type: ignore[attr-defined]
        self.n_points = N
        production = scenario.points.production  # type: ignore[attr-defined]
        self.z0, p_true = field_inputs(N, production, initial_field, true_production)
        self.random_production = random_production
        self.p_det = p_true
        self.p_true = p_true
        if random_production is not None:
            k = float(random_production)
            if not (np.isfinite(k) and k > 0):
                msg = f"random_production must be a rate scale > 0 (got {random_production})"
                raise InputError(msg)
            self.p_det = np.zeros(N)
        dp = dict(decision_points or {})
        unknown = sorted(set(dp) - set(self.names))
        if unknown:
            msg = (f"decision_points names robot {unknown[0]!r}, which is not in the scenario "
                   f"(robots: {', '.join(self.names)})")
            raise InputError(msg)
        self.supervisor = (None if zones is None else
                           OnlineSupervisor(zones, self.names, self.lengths.tolist()))
        # Per robot: sorted in-lap break positions in [0, L), which of them are decisions,
        # and the zone events (kind, zone) at each.
        self._breaks: list[FloatArray] = []
        self._decide: list[NDArray[np.bool_]] = []
        self._zone_events: list[dict[int, list[tuple[int, int]]]] = []
        for r, name in enumerate(self.names):
            L = self.lengths[r]
            lim = np.asarray(self.limits[r].breakpoints[:-1], dtype=np.float64)
            d = np.asarray(dp.get(name, np.empty(0)), dtype=np.float64).ravel()
            if d.size and (not np.all(np.isfinite(d)) or np.any(d < 0) or np.any(d > L)):
                msg = (f"decision_points[{name!r}] must be arc lengths in [0, {L}] m "
                       f"(got {d.min()} .. {d.max()})")
                raise InputError(msg)
            d = np.where(d == L, 0.0, d)
            ev = [] if self.supervisor is None else self.supervisor.events[r]
            b = np.union1d(np.union1d(lim, d), np.array([e[0] for e in ev], dtype=np.float64))
            self._breaks.append(b)
            self._decide.append(np.isin(b, d))
            at: dict[int, list[tuple[int, int]]] = {}
            for pos, kind, zid in ev:
                at.setdefault(int(np.searchsorted(b, pos)), []).append((kind, zid))
            self._zone_events.append(at)
        self.reset(None)

    # ------------------------------------------------------------------ state
    def reset(self, seed: int | None) -> None:
        """Back to t = 0: robots at their starts, the initial field, a new deposit stream."""
        R = len(self.names)
        self.t = 0.0
        self.lap = np.zeros(R, dtype=np.int64)
        self.pos = self.starts.copy()
        self.speed = np.zeros(R)
        self.z = self.z0.copy()
        self.peak_field = float(self.z.max(initial=0.0))
        self._knots_t: list[list[float]] = [[0.0] for _ in range(R)]
        self._knots_s: list[list[float]] = [[float(s)] for s in self.starts]
        self.deposits = None
        if self.random_production is not None:
            self.deposits = DepositSource(self.p_true, float(self.random_production), seed)
        if self.supervisor is not None:
            self.supervisor.start(self.starts.tolist(), [self.limits_at(r)[1] for r in range(R)])

    def unwrapped(self, r: int) -> float:
        """Unwrapped arc length of robot ``r`` (m), ``lap · L + position``."""
        return float(self.lap[r]) * float(self.lengths[r]) + float(self.pos[r])

    def limits_at(self, r: int) -> tuple[float, float]:
        """Speed limits ``(v_min, v_max)`` of robot ``r`` at its position, m/s."""
        lo, hi = self.limits[r].at(self.pos[r])
        return float(lo), float(hi)

    def trajectories(self) -> tuple[Trajectory, ...]:
        """The motion driven so far, one exact Trajectory per robot (needs t > 0)."""
        return tuple(
            Trajectory(np.array(t), np.array(s), float(L))
            for t, s, L in zip(self._knots_t, self._knots_s, self.lengths, strict=True)
        )

    def _next_break(self, r: int) -> tuple[float, bool, int]:
        """Distance to robot ``r``'s next break (m), whether it is a decision, its index."""
        b = self._breaks[r]
        L = float(self.lengths[r])
        j = int(np.searchsorted(b, self.pos[r], side="right"))
        if j < b.size:
            return float(b[j]) - float(self.pos[r]), bool(self._decide[r][j]), j
        # The next break is b[0] on the next lap (b[0] = 0 always: limits start at 0).
        return L - float(self.pos[r]), bool(self._decide[r][0]), b.size

    def _zone_step(self, hit: NDArray[np.bool_], nxt: NDArray[np.intp], v: FloatArray,
                   t: float, t_next: float) -> None:
        """Waiting time of the stretch, then the zone events of the robots that landed on
        one: releases first, then requests in key order."""
        sup = self.supervisor
        assert sup is not None
        for r in range(len(self.names)):
            if sup.waiting[r] is not None:
                sup.wait_time[r] += t_next - t
        todo = []
        for ri in np.flatnonzero(hit).tolist():
            j = int(nxt[ri]) % self._breaks[ri].size  # the wrap lands on b[0] = 0
            todo += [(kind, ri, zid) for kind, zid in self._zone_events[ri].get(j, [])]
        for kind, r, zid in sorted(todo, key=lambda e: (e[0], e[1])):
            if kind == RELEASE:
                sup.release(r, zid)
        reqs = [(r, zid) for kind, r, zid in todo if kind == REQUEST]
        reqs.sort(key=lambda rz: sup._key(rz[0], rz[1], t_next, float(self.pos[rz[0]]),
                                          float(v[rz[0]])))
        for r, zid in reqs:
            sup.request(r, zid, t_next, float(self.pos[r]), float(v[r]))

    # ------------------------------------------------------------------ motion
    def advance(self, speeds: Sequence[float], t_end: float, *, unit: bool = False) -> Interval:
        """Drive every robot at ``speeds[r]`` (clipped to its limits) until ``t_end`` or a
        decision point, and integrate the field exactly over the interval driven.

        With ``unit`` the values are fractions in [0, 1] of each piece's range:
        ``v = v_min + a (v_max - v_min)`` (clipped to [0, 1] first)."""
        R = len(self.names)
        t0 = self.t
        wish = np.asarray(speeds, dtype=np.float64)
        if wish.shape != (R,) or not np.all(np.isfinite(wish)):
            msg = f"need one finite speed per robot, shape ({R},) (got {wish.tolist()})"
            raise InputError(msg)
        if not t_end > t0:
            msg = f"t_end must be after the current time {t0} s (got {t_end})"
            raise InputError(msg)
        t = t0
        v = np.zeros(R)
        start_knots = [len(k) for k in self._knots_t]
        while t < t_end:
            dist = np.empty(R)
            decide = np.zeros(R, dtype=bool)
            nxt = np.zeros(R, dtype=np.intp)
            for r in range(R):
                lo, hi = self.limits_at(r)
                if self.supervisor is not None and self.supervisor.waiting[r] is not None:
                    v[r] = 0.0  # stopped at a stop point until the zone is granted
                elif unit:
                    v[r] = lo + min(max(wish[r], 0.0), 1.0) * (hi - lo)
                else:
                    v[r] = min(max(wish[r], lo), hi)
                dist[r], decide[r], nxt[r] = self._next_break(r)
            with np.errstate(divide="ignore"):
                tau = np.where(v > 0, dist / np.where(v > 0, v, 1.0), np.inf)
            dt = min(float(tau.min()), t_end - t)
            t_next = t_end if dt == t_end - t else t + dt
            hit = tau <= dt
            for r in range(R):
                if hit[r] and nxt[r] == self._breaks[r].size:
                    self.lap[r] += 1
                    self.pos[r] = 0.0
                elif hit[r]:
                    # Land exactly on the break, so the next lookup sees the next piece.
                    self.pos[r] = self._breaks[r][nxt[r]]
                else:
                    self.pos[r] = min(self.pos[r] + v[r] * dt, float(np.nextafter(
                        self.pos[r] + dist[r], -np.inf)))
                if t_next > self._knots_t[r][-1]:
                    self._knots_t[r].append(t_next)
                    self._knots_s[r].append(self.unwrapped(r))
                else:  # a stretch shorter than the rounding of t: no new knot
                    self._knots_s[r][-1] = self.unwrapped(r)
            if self.supervisor is not None:
                self._zone_step(hit, nxt, v, t, t_next)
            t = t_next
            if np.any(hit & decide):
                break
        self.speed = v.copy()
        trs = []
        for r in range(R):
            ts = np.array(self._knots_t[r][start_knots[r] - 1:])
            ss = np.maximum.accumulate(np.array(self._knots_s[r][start_knots[r] - 1:]))
            trs.append(Trajectory(ts, ss, float(self.lengths[r])))
        out = integrate(self.arcs, self.consumption, self.p_det, trs, t0, t,
                        self.z, np.array([t]), deposits=self.deposits)
        self.z = out.final
        self.t = t
        self.peak_field = max(self.peak_field, float(out.peak.max(initial=0.0)))
        return Interval(t0, t, out.peak, v.copy())
