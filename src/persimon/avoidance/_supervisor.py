r"""The stop-and-go supervisor: an exact discrete-event simulation of who waits.

Every robot follows its motion exactly (its profile, with the ramps of its drivable profile
where it has limits). Along its path it meets, per zone, a *request* event at the braking
point and a *release* event at the exit.

* The request is made at the *braking point* ``q``: the first point where the robot's
  profile speed exceeds the braking curve ``v² = 2 d (stop − s)`` to the stop point (``d``
  the robot's braking limit; :func:`~persimon.motion.braking_start`), so the engine decides
  before the robot would have to start braking; but not before the robot's previous exit
  (it asks only once it has left the previous zone; with less room it brakes harder). It
  is granted at once if the zone is free; otherwise the robot brakes along ``min(profile,
  braking curve)`` to rest *exactly at the stop point* and joins the zone's queue. The stop
  point is one braking distance at the fastest speed plus the reaction latency before the
  entry, so the robot rests outside the zone.
* The holder releases the zone at its exit; the zone is then granted to the queued robot
  the policy ranks first, which re-accelerates at its limit ``a`` from wherever the grant
  finds it (at rest, or still braking) along ``min(profile, v_g² + 2 a (s − s_g))`` until
  it rejoins its profile. The motions are :class:`~persimon.motion.Leg` objects, so every
  event (exits, the next braking points) happens at its exact time on the physical motion
  and the trajectories are continuous in speed with ``|a|`` within the limits.
* Braking and restarting cost time. A :class:`Stop` records the time lost against the
  profile: from the request at ``(t_q, q)`` to the rejoin ``(t_j, s_j)``, ``t_j − t_q −
  t_profile(q → s_j)``. At constant speed ``v`` a full stop loses its wait at rest plus
  ``v/(2d) + v/(2a)``; a grant while braking at speed ``v − Δv`` loses ``Δv²/(2dv) +
  Δv²/(2av)``. Without limits (``braking=None``) stops are instantaneous at the stop point
  and the time lost is the wait.
* While a robot waits, its footprint keeps acting (the trajectory has a flat stretch).

Policies (the key is computed once, when the robot requests; smallest key first):

``fcfs``
    First come, first served: the order in which robots reach their stop points, which the
    supervisor predicts exactly from the trajectories. Ties: the earlier predicted
    (unimpeded) arrival at the entry, then scenario order of the robots.
``tightest-margin``
    Priority to the robot whose margin is tightest, with ageing: a robot's priority after
    waiting ``w`` seconds is ``w - θ_r`` with handicap ``θ_r = A (m_r - m_min) /
    (m_max - m_min)`` in seconds (``m_r`` the robot's margin, ``A`` the ageing horizon), so
    the key is the *virtual request time* ``t_request + θ_r``. The robot with the tightest
    margin has no handicap; any other robot is overtaken only by requests made less than
    ``A`` seconds after its own, so nobody starves (bound in ``_margin.py``).

Deadlock: with merged zones (stop points outside every zone, non-overlapping zones along
each path) a robot holds at most one zone and never waits while holding one, so every
waiting robot waits for a *moving* robot that leaves the zone within its traversal time:
the wait-for graph has no cycle (docs/avoidance.md). The runtime still builds the wait-for
chain whenever a robot stops and raises :class:`~persimon.errors.DeadlockError` naming the
cycle, so a broken zone table fails loudly instead of hanging.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import numpy as np
from numpy.typing import NDArray

from persimon.avoidance._distance import min_distance_exact
from persimon.avoidance._zones import Zone, find_zones
from persimon.errors import DeadlockError, InputError, ScenarioError
from persimon.geometry._polyline import wrap
from persimon.motion import (
    DrivableProfile,
    Leg,
    SpeedProfile,
    Trajectory,
    braking_start,
    span_time,
)

__all__ = [
    "POLICIES",
    "Braking",
    "Policy",
    "Stop",
    "SupervisedRun",
    "Supervisor",
    "braking_of",
    "commit_points",
    "supervise",
]

FloatArray = NDArray[np.float64]
Policy = Literal["fcfs", "tightest-margin"]
POLICIES: tuple[str, ...] = ("fcfs", "tightest-margin")

_RELEASE, _REQUEST = 0, 1  # releases first when two events coincide


@dataclass(frozen=True)
class Braking:
    """A robot's longitudinal limits for stop-and-go (m/s²).

    Attributes
    ----------
    deceleration : float
        Braking limit ``d`` (> 0).
    acceleration : float
        Restart limit ``a`` (> 0).
    """

    deceleration: float
    acceleration: float

    def __post_init__(self) -> None:
        for name in ("deceleration", "acceleration"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                msg = f"braking {name} must be a finite number > 0 m/s² (got {value})"
                raise InputError(msg)

    def distance(self, v: float) -> float:
        """Braking distance ``v²/(2d)`` (m) from speed ``v`` (m/s)."""
        return v * v / (2.0 * self.deceleration)

    def loss(self, v: float) -> float:
        """Time lost (s) by a full stop from ``v`` and the restart: ``v/(2d) + v/(2a)``."""
        return v / (2.0 * self.deceleration) + v / (2.0 * self.acceleration)


BrakingSpec = Braking | Mapping[str, Braking] | None


def braking_of(scenario: Any) -> dict[str, Braking]:
    """Per robot, the limits stop-and-go uses: the speed block's ``max_decel``/``max_accel``
    where given, otherwise the robot model's bound, otherwise the scenario's
    ``avoidance.braking_deceleration`` for both."""
    out = {}
    d0 = float(scenario.avoidance.braking_deceleration)
    for r in scenario.robots:
        sp = getattr(r, "speed", None)
        model = getattr(r, "model", None)
        bound = None if model is None else getattr(model, "acceleration_bound", None)
        # Limits per stretch of path (inf: none there): the weakest one anywhere governs
        # (longest braking distance, longest restart).
        d = _weakest(getattr(sp, "max_decel", None)) or bound or d0
        a = _weakest(getattr(sp, "max_accel", None)) or bound or d
        out[str(r.name)] = Braking(float(d), float(a))
    return out


def _weakest(limits: Any) -> float | None:
    """Smallest finite limit (m/s²) of a scalar or per-stretch array; None if none given."""
    if limits is None:
        return None
    arr = np.atleast_1d(np.asarray(limits, dtype=np.float64))
    arr = arr[np.isfinite(arr)]
    return float(arr.min()) if arr.size else None


def _braking_for(spec: BrakingSpec, name: str) -> Braking | None:
    if spec is None or isinstance(spec, Braking):
        return spec
    return spec.get(name)


def stop_speed(profile: SpeedProfile, stop: float) -> float:
    """Profile speed (m/s) on the stretch just before the stop point ``stop`` (m)."""
    L = profile.length
    return float(profile.speed_at((stop - 1e-9 * max(1.0, L)) % L))


def commit_points(zones: Sequence[Zone], motions: Mapping[str, SpeedProfile | DrivableProfile],
                  braking: BrakingSpec) -> dict[tuple[int, str], tuple[float, float]]:
    """Per (zone, robot): ``(D', d)``, the distance (m) from the request point to the stop
    point and the deceleration (m/s²) the robot brakes at if it must stop there.

    The request point is where braking must begin (:func:`~persimon.motion.braking_start`
    on the robot's motion, at its braking limit), but not before the exit of the robot's
    previous zone (it asks only once it has left it); with less room the robot brakes harder
    (``d`` above the limit). Without limits (``braking=None``) ``D' = 0`` and ``d = inf``.
    """
    spans: dict[str, list[tuple[float, float]]] = {}
    for z in zones:
        for m in z.members:
            spans.setdefault(m.name, []).append((m.entry, m.exit))
    out = {}
    for z in zones:
        for m in z.members:
            drv = _drivable(motions[m.name])
            b = _braking_for(braking, m.name)
            if b is None:
                out[(z.id, m.name)] = (0.0, math.inf)
                continue
            L = drv.length
            room = min(_room(m.stop, m.entry, spans[m.name], L), L)
            stop = m.stop + L
            q, d = braking_start(drv, stop, b.deceleration, stop - room)
            out[(z.id, m.name)] = (stop - q, d)
    return out


def _drivable(motion: SpeedProfile | DrivableProfile) -> DrivableProfile:
    return motion if isinstance(motion, DrivableProfile) else DrivableProfile(motion)


@dataclass(frozen=True)
class Stop:
    """One wait of a robot at a stop point.

    Attributes
    ----------
    where_s : float
        Unwrapped arc length (m) of the stop point where the robot comes to rest if it is
        not granted while braking (``where_s mod L`` on the path; a robot that starts past
        its stop point rests where it starts).
    at_t : float
        Time (s) of the request the robot was refused: it starts braking then.
    duration_s : float
        Time lost (s), > 0, against its profile: the wait at rest plus braking and restart
        losses, until it rejoins its profile (the last one may be cut by the end of the
        run: the loss up to then).
    zone_id : int
        The zone the robot waits for.
    """

    where_s: float
    at_t: float
    duration_s: float
    zone_id: int


@dataclass(frozen=True, eq=False)
class SupervisedRun:
    """Result of :func:`supervise`.

    Attributes
    ----------
    duration : float
        Simulated time (s).
    policy : str
        The policy used.
    zones : tuple of Zone
        The zone table.
    trajectories : dict of str to Trajectory
        Exact trajectories with the stops inserted.
    stops : dict of str to tuple of Stop
        Every wait, per robot, in time order.
    min_distance : dict of str to dict of str to float
        Exact minimum centre distance (m) reached to every other robot over the run.
    laps_completed : dict of str to int
        Full laps from the start position.
    grants : dict of int to int
        Number of times each zone was granted.
    """

    duration: float
    policy: str
    zones: tuple[Zone, ...]
    trajectories: dict[str, Trajectory]
    stops: dict[str, tuple[Stop, ...]]
    min_distance: dict[str, dict[str, float]]
    laps_completed: dict[str, int]
    grants: dict[int, int] = field(default_factory=dict)

    def stop_time(self, name: str) -> float:
        """Total waiting time (s) of robot ``name``."""
        return float(sum(s.duration_s for s in self.stops[name]))

    def stop_time_per_lap(self, name: str, start: float, length: float) -> FloatArray:
        """Waiting time (s) of robot ``name`` in each lap counted from ``start`` (m).

        Lap ``k`` holds the waits at unwrapped ``s`` in ``[start + kL, start + (k+1)L)``;
        shape (laps_completed + 1,).
        """
        n = self.laps_completed[name] + 1
        out = np.zeros(n)
        for s in self.stops[name]:
            k = math.floor((s.where_s - start) / length + 1e-12)
            if 0 <= k < n:
                out[k] += s.duration_s
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: per robot the stops and the minimum distances."""
        return {
            "policy": self.policy,
            "duration": self.duration,
            "robots": {
                name: {
                    "laps_completed": self.laps_completed[name],
                    "stop_time": self.stop_time(name),
                    "stops": [
                        {"where": s.where_s, "at": s.at_t, "duration": s.duration_s,
                         "zone": s.zone_id}
                        for s in self.stops[name]
                    ],
                    "min_distance": dict(self.min_distance[name]),
                }
                for name in self.trajectories
            },
        }


# --------------------------------------------------------------------------- the engine


@dataclass
class _Robot:
    index: int
    name: str
    drv: DrivableProfile
    L: float
    start: float
    events: list[tuple[float, int, int]]  # (position in [0, L), kind, zone id), sorted
    leg: Leg
    braking: Braking | None = None
    # state
    ptr: int = 0
    lap: int = 0
    waiting_for: int | None = None
    wait_since: float = 0.0
    held: set[int] = field(default_factory=set)
    legs: list[tuple[Leg, float]] = field(default_factory=list)  # driven, with end times
    stops: list[Stop] = field(default_factory=list)
    # per zone: (D' from the request point to the stop point, braking deceleration)
    brake: dict[int, tuple[float, float]] = field(default_factory=dict)
    # the current wait: (t_request, s_request, stop point, zone)
    pending: tuple[float, float, float, int] | None = None
    # the last stop while its restart has not rejoined the profile: (index, t_q, s_q)
    ramping: tuple[int, float, float] | None = None

    @property
    def acc(self) -> float:
        return math.inf if self.braking is None else self.braking.acceleration

    def next_event(self) -> tuple[float, float, int, int]:
        """(time, unwrapped position, kind, zone) of the next event on the path."""
        pos, kind, z = self.events[self.ptr]
        u = self.lap * self.L + pos
        return self.leg.time_at(u), u, kind, z

    def advance(self) -> None:
        self.ptr += 1
        if self.ptr == len(self.events):
            self.ptr = 0
            self.lap += 1

    def switch(self, t: float, leg: Leg) -> None:
        """Drive ``leg`` from ``t`` on (the current one ends there)."""
        self.legs.append((self.leg, t))
        self.leg = leg

    def lost(self, t: float, t_q: float, s_q: float) -> float:
        """Time lost (s) since the request at ``(t_q, s_q)`` up to ``t``, against the profile."""
        s, _ = self.leg.state(t)
        return t - t_q - span_time(self.drv, s_q, s)


@dataclass
class _ZoneState:
    holder: int | None = None
    queue: list[tuple[tuple[float, float, int], int]] = field(default_factory=list)
    grants: int = 0

class Supervisor:
    """Zone table plus policy: runs the stop-and-go supervision of a team.

    Parameters
    ----------
    zones : sequence of Zone
        The zone table (:func:`~persimon.avoidance.find_zones`).
    policy : {"fcfs", "tightest-margin"}
        Who gets a contended zone (module docstring).
    margins : mapping of str to float, optional
        Per-robot margin ``m_r`` (field units/s) for ``tightest-margin``; robots missing from
        it get the largest given margin (no priority). Ignored by ``fcfs``.
    ageing : float, optional
        Ageing horizon ``A`` in seconds for ``tightest-margin`` (> 0): the largest handicap.
        Default: the mean of the profiles' periods divided by 4.
    braking : Braking or mapping of str to Braking, optional
        The robots' braking and restart limits; ``None`` (default): instantaneous stops at
        the stop point (module docstring).
    """

    #: The policy names accepted by :class:`Supervisor` and :func:`supervise`.
    policies: tuple[str, ...] = POLICIES

    def __init__(self, zones: Sequence[Zone], policy: str = "fcfs", *,
                 margins: Mapping[str, float] | None = None,
                 ageing: float | None = None, braking: BrakingSpec = None) -> None:
        if policy not in POLICIES:
            msg = f"policy must be one of {', '.join(POLICIES)} (got {policy!r})"
            raise InputError(msg)
        if ageing is not None and not (math.isfinite(ageing) and ageing > 0):
            msg = f"ageing horizon must be a time > 0 s (got {ageing})"
            raise InputError(msg)
        self.zones = tuple(zones)
        self.policy = policy
        self.margins = dict(margins or {})
        self.ageing = ageing
        self.braking = braking

    def handicaps(self, names: Sequence[str], periods: Sequence[float]) -> dict[str, float]:
        """Handicap ``θ_r`` (s) of every robot under the policy (all 0 for ``fcfs``)."""
        if self.policy == "fcfs" or not self.margins:
            return dict.fromkeys(names, 0.0)
        A = self.ageing if self.ageing is not None else float(np.mean(periods)) / 4.0
        m = {n: float(self.margins.get(n, max(self.margins.values()))) for n in names}
        lo, hi = min(m.values()), max(m.values())
        if hi - lo <= 0:
            return dict.fromkeys(names, 0.0)
        return {n: A * (m[n] - lo) / (hi - lo) for n in names}

    def run(self, names: Sequence[str], profiles: Sequence[SpeedProfile],
            starts: Sequence[float], duration: float,
            paths: Sequence[Any] | None = None) -> SupervisedRun:
        """Simulate ``duration`` seconds of supervised motion.

        Parameters
        ----------
        names : sequence of str
            Robot names, in scenario order (the last tie-break).
        profiles : sequence of SpeedProfile
            Each robot's speed controller.
        starts : sequence of float
            Start arc length of each robot (m).
        duration : float
            Simulated time (s), > 0.
        paths : sequence of ClosedPath, optional
            Needed for the exact minimum distances (left empty without).

        Raises
        ------
        ScenarioError
            If two robots start inside the same zone.
        DeadlockError
            If robots wait for each other in a cycle (only with an invalid zone table).
        """
        duration = float(duration)
        if not (math.isfinite(duration) and duration > 0):
            msg = f"duration must be a time > 0 s (got {duration})"
            raise InputError(msg)
        index = {n: i for i, n in enumerate(names)}
        drvs = [_drivable(p) for p in profiles]
        robots = [
            _Robot(i, n, d, d.length, float(s0), [], Leg.cruising(d, 0.0, float(s0)),
                   braking=_braking_for(self.braking, n))
            for i, (n, d, s0) in enumerate(zip(names, drvs, starts, strict=True))
        ]
        spans: dict[int, list[tuple[float, float]]] = {i: [] for i in range(len(robots))}
        for zn in self.zones:
            for m in zn.members:
                if m.name in index:
                    spans[index[m.name]].append((m.entry, m.exit))
        handicap = self.handicaps(names, [p.period for p in profiles])
        zstate = {z.id: _ZoneState() for z in self.zones}
        zone_by_id = {z.id: z for z in self.zones}
        initial_requests: list[tuple[int, int]] = []
        initial_stop: dict[tuple[int, int], float] = {}
        for zn in self.zones:
            for m in zn.members:
                if m.name not in index:
                    msg = (f"zone {zn.id} names robot {m.name!r}, which is not in the team "
                           f"({', '.join(names)})")
                    raise InputError(msg)
        commits = commit_points(self.zones, dict(zip(names, drvs, strict=True)), self.braking)
        for zn in self.zones:
            for m in zn.members:
                rb = robots[index[m.name]]
                L = rb.L
                dist, dec = commits[(zn.id, m.name)]
                # In [0, L): `%` gives L itself for a request point a rounding error before
                # 0, and an event there fires a lap late (the robot then drove into a zone
                # another robot held: found by the supervisor's hypothesis test).
                q = _snap_to_exit(float(wrap(m.stop - dist, L)), spans[rb.index], L)
                rb.brake[zn.id] = (dist, dec)
                rb.events.append((q, _REQUEST, zn.id))
                rb.events.append((m.exit % L, _RELEASE, zn.id))
                # Where the start lies in the cycle request -> stop -> entry -> exit.
                delta = (rb.start - q) % L
                a = (m.entry - q) % L
                e = a + (m.exit - m.entry)
                if a <= delta < e:
                    st = zstate[zn.id]
                    if st.holder is not None:
                        msg = (
                            f"robots {names[st.holder]!r} and {m.name!r} both start inside "
                            f"zone {zn.id}; at most one robot may be inside a zone — move one "
                            f"start (robots[{index[m.name]}].start) outside it"
                        )
                        raise ScenarioError(msg)
                    st.holder = rb.index
                    rb.held.add(zn.id)
                elif 0 < delta < a:
                    # Past the request point: it asks at once and stops at its stop point
                    # (braking harder if it is past the braking point; at once if past the
                    # stop point).
                    initial_requests.append((rb.index, zn.id))
                    initial_stop[(rb.index, zn.id)] = rb.start + max(0.0, dist - delta)
        for rb in robots:
            rb.events.sort(key=lambda ev: (ev[0], ev[1]))
            if rb.events:
                # First event at or after the start (an event exactly at the start fires).
                rb.lap = math.floor(rb.start / rb.L)
                pos = rb.start - rb.lap * rb.L
                k = next((i for i, ev in enumerate(rb.events) if ev[0] >= pos), None)
                if k is None:
                    rb.ptr, rb.lap = 0, rb.lap + 1
                else:
                    rb.ptr = k

        def key(rb: _Robot, t: float, s: float, z: int) -> tuple[float, float, int]:
            m = zone_by_id[z].member(rb.name)
            # Unimpeded arrival at the entry from where the robot requests (tie-break).
            ahead = span_time(rb.drv, s, s + (m.entry - s) % rb.L)
            if self.policy == "fcfs":
                return (t, t + ahead, rb.index)
            return (t + handicap[rb.name], t + ahead, rb.index)

        def request(rb: _Robot, t: float, s: float, z: int, stop: float | None = None) -> None:
            st = zstate[z]
            if st.holder is None or st.holder == rb.index:
                if st.holder is None:
                    st.grants += 1
                st.holder = rb.index
                rb.held.add(z)
                return
            dist, dec = rb.brake[z]
            stop_u = s + dist if stop is None else stop
            _, v = rb.leg.state(t)
            # Brake along min(profile, restart line, braking line) to rest at the stop point.
            rb.switch(t, Leg.stopping(rb.drv, t, s, v, stop=stop_u, dec=dec, acc=rb.acc))
            rb.waiting_for, rb.wait_since = z, t
            rb.pending = (t, s, stop_u, z)
            st.queue.append((key(rb, t, s, z), rb.index))
            check_cycle(rb)

        def check_cycle(rb: _Robot) -> None:
            chain = [rb.index]
            x = rb
            while x.waiting_for is not None:
                h = zstate[x.waiting_for].holder
                assert h is not None
                if h in chain:
                    cyc = chain[chain.index(h):]
                    parts = []
                    for i in cyc:
                        zw = robots[i].waiting_for
                        assert zw is not None
                        holder = zstate[zw].holder
                        assert holder is not None
                        parts.append(f"{names[i]} waits for zone {zw} held by {names[holder]}")
                    desc = ", ".join(parts)
                    msg = (
                        f"deadlock at t = {rb.wait_since:.6g} s: {desc}; the zone table lets a "
                        f"robot hold one zone while waiting for another — rebuild it with "
                        f"find_zones (stop points outside every zone)"
                    )
                    raise DeadlockError(msg)
                chain.append(h)
                x = robots[h]

        def release(rb: _Robot, t: float, z: int) -> None:
            st = zstate[z]
            if st.holder != rb.index:
                return
            rb.held.discard(z)
            st.holder = None
            if st.queue:
                st.queue.sort()
                _, w = st.queue.pop(0)
                wr = robots[w]
                st.holder = w
                st.grants += 1
                wr.held.add(z)
                assert wr.pending is not None
                t_q, s_q, stop_u, _z = wr.pending
                s, v = wr.leg.state(t)
                # Re-accelerate from where the grant finds it (at rest, or still braking).
                wr.switch(t, Leg.going(wr.drv, t, s, v, acc=wr.acc))
                lost = wr.leg.t_j - t_q - span_time(wr.drv, s_q, wr.leg.s_j)
                if lost > 0:
                    wr.stops.append(Stop(stop_u, t_q, lost, z))
                    wr.ramping = (len(wr.stops) - 1, t_q, s_q)
                wr.pending = None
                wr.waiting_for = None

        def initial_key(iz: tuple[int, int]) -> tuple[float, float, int]:
            return key(robots[iz[0]], 0.0, robots[iz[0]].start, iz[1])

        for i, zi in sorted(initial_requests, key=initial_key):
            request(robots[i], 0.0, robots[i].start, zi, initial_stop[(i, zi)])

        while True:
            best: tuple[float, int, int, float, int] | None = None
            for rb in robots:
                if not rb.events:
                    continue
                t, u, kind, z = rb.next_event()
                cand = (t, kind, rb.index, u, z)
                if best is None or cand < best:
                    best = cand
            if best is None or best[0] > duration:
                break
            t, kind, i, u, z = best
            rb = robots[i]
            rb.advance()
            if kind == _RELEASE:
                release(rb, t, z)
            else:
                request(rb, t, u, z)

        trajectories: dict[str, Trajectory] = {}
        stops: dict[str, tuple[Stop, ...]] = {}
        laps: dict[str, int] = {}
        for rb in robots:
            if rb.pending is not None:
                # Still waiting at the end: the time lost so far.
                t_q, s_q, stop_u, zw = rb.pending
                lost = rb.lost(duration, t_q, s_q)
                if lost > 0:
                    rb.stops.append(Stop(stop_u, t_q, lost, zw))
            elif rb.ramping is not None and rb.leg.t_j > duration:
                # The run ends inside the restart ramp: the loss up to the end.
                k, t_q, s_q = rb.ramping
                s0 = rb.stops[k]
                rb.stops[k] = Stop(s0.where_s, s0.at_t, max(rb.lost(duration, t_q, s_q), 0.0),
                                   s0.zone_id)
            rb.legs.append((rb.leg, duration))
            parts = [p for p in (lg.trajectory(t_end) for lg, t_end in rb.legs) if p is not None]
            traj = Trajectory.concatenate(parts, tol=1e-7)
            trajectories[rb.name] = traj
            stops[rb.name] = tuple(rb.stops)
            laps[rb.name] = math.floor((float(traj.s[-1]) - rb.start) / rb.L + 1e-12)
        mind: dict[str, dict[str, float]] = {n: {} for n in names}
        if paths is not None:
            for a in range(len(names)):
                for b in range(a + 1, len(names)):
                    d, _ = min_distance_exact(paths[a], trajectories[names[a]], paths[b],
                                              trajectories[names[b]])
                    mind[names[a]][names[b]] = d
                    mind[names[b]][names[a]] = d
        return SupervisedRun(
            duration=duration, policy=self.policy, zones=self.zones,
            trajectories=trajectories, stops=stops, min_distance=mind, laps_completed=laps,
            grants={zid: st.grants for zid, st in zstate.items()},
        )


def _snap_to_exit(q: float, spans: Sequence[tuple[float, float]], L: float) -> float:
    """The request point ``q``, put exactly on a zone exit it lies just before to rounding.

    A request clamped to the robot's previous exit (:func:`_room`; its own zone's, when one
    zone covers most of the loop) comes back from ``stop - (stop - exit)`` a few ulps early;
    the exit's release must fire first, or a robot still holding that zone grants itself its
    next passage (found by the supervisor's hypothesis test) or holds one zone while asking
    for the next.
    """
    tol = 8.0 * np.finfo(np.float64).eps * L
    for _e_in, e_out in spans:
        gap = e_out % L - q
        gap = gap + L if gap < -0.5 * L else gap
        if 0.0 < gap <= tol * max(1.0, abs(e_out) / L):
            return e_out % L
    return q


def _room(stop: float, entry: float, spans: Sequence[tuple[float, float]], L: float) -> float:
    """Longest braking stretch ending at ``stop`` that starts at or after the exit of the
    robot's previous zone (it asks for a zone only once it has left the previous one)."""
    # Every zone of the robot (its own one too: a zone can cover most of a loop) lies behind
    # the stop point, which is outside all of them; the nearest exit bounds the stretch.
    return min(((stop - e_out) % L for _e_in, e_out in spans), default=math.inf)


def supervise(
    scenario: Any,
    profiles: Mapping[str, SpeedProfile | DrivableProfile],
    duration: float,
    *,
    policy: str = "fcfs",
    zones: Sequence[Zone] | None = None,
    margins: Mapping[str, float] | None = None,
    ageing: float | None = None,
    braking: BrakingSpec | Literal["scenario"] = "scenario",
) -> SupervisedRun:
    """Run the stop-and-go supervisor on a scenario for ``duration`` seconds.

    Parameters
    ----------
    scenario : Scenario
        The team (paths, starts, body radii, avoidance settings).
    profiles : mapping of robot name to SpeedProfile
        Each robot's controller (e.g. from a solution).
    duration : float
        Simulated time in seconds.
    policy : {"fcfs", "tightest-margin"}
        Who waits (see :class:`Supervisor`).
    zones : sequence of Zone, optional
        The zone table; default :func:`~persimon.avoidance.find_zones` of the scenario.
    braking : Braking, mapping of str to Braking, "scenario" or None
        Braking and restart limits (default: :func:`braking_of` the scenario); ``None``:
        instantaneous stops.
    margins : mapping of str to float, optional
        Per-robot margins for ``tightest-margin``; default :func:`robot_margins` of the
        scenario with these profiles.
    ageing : float, optional
        Ageing horizon (s) of ``tightest-margin``.

    Returns
    -------
    SupervisedRun
        Trajectories with stops, the stops, exact minimum distances and laps.
    """
    names = [r.name for r in scenario.robots]
    missing = [n for n in names if n not in profiles]
    if missing:
        msg = f"no speed profile for robot(s) {', '.join(missing)}; give one per robot"
        raise InputError(msg)
    for r in scenario.robots:
        if abs(profiles[r.name].length - r.path.length) > 1e-6 * max(1.0, r.path.length):
            msg = (f"the profile of robot {r.name!r} is for a path of length "
                   f"{profiles[r.name].length} m, but its path is {r.path.length} m long")
            raise InputError(msg)
    if zones is None:
        zones = find_zones(scenario)
    if policy == "tightest-margin" and margins is None:
        from persimon.avoidance._margin import robot_margins

        margins = robot_margins(scenario, cast(Mapping[str, SpeedProfile], profiles))
    if isinstance(braking, str):
        braking = braking_of(scenario)
    sup = Supervisor(zones, policy, margins=margins, ageing=ageing, braking=braking)
    # A DrivableProfile offers what the engine uses of a SpeedProfile (length, period,
    # time_to, position_after), and _knots moves it with Trajectory.from_profile, ramps included.
    moves = [cast(SpeedProfile, profiles[n]) for n in names]
    return sup.run(names, moves, [float(r.start) for r in scenario.robots],
                   duration, paths=[r.path for r in scenario.robots])
