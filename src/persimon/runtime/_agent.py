"""One robot as its own process: speed controller, zone protocol and unicycle tracking.

The agent knows its own path, its own speed profile and the zone table, nothing about the
other robots' controllers. It learns about the others only through zone protocol messages
and liveliness tokens; the pose batches it publishes are for the monitor.

Simulated time is ``(wall − epoch) × speedup``: all agents of a run share the wall-clock
``epoch``, so their simulated clocks agree to within the clock skew of the machines.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from persimon.errors import InputError, RuntimeFault
from persimon.runtime._messages import PoseMessage
from persimon.runtime._models import make_tracker
from persimon.runtime._protocol import ZoneProtocol
from persimon.runtime._reference import ReferenceMotion
from persimon.runtime._tracking import PathSampler, TrackerGains
from persimon.runtime._transport import Faults, LivelinessEvent, Transport

__all__ = ["Agent", "AgentConfig", "ZoneLeg"]

log = logging.getLogger("persimon.runtime")


@dataclass(frozen=True)
class AgentConfig:
    """Run-time settings of an agent (all times in wall seconds unless said otherwise).

    Attributes
    ----------
    session : str
        Session name shared by the agents of one run.
    speedup : float
        Simulated seconds per wall second.
    epoch : float or None
        Wall time (``time.time()``) of simulated time 0; ``None``: when the agent starts.
    wait_start : bool
        Ignore ``epoch`` and wait for the runner's start message, which carries it.
    start_timeout : float
        Longest wait for the start message (wall s).
    exit_with_parent : bool
        Stop when the parent process (the runner) is gone, so no agent outlives a crashed
        runner.
    duration : float
        Simulated seconds to run (``inf``: until killed).
    dt : float
        Simulated integration step of the reference and the unicycle (s).
    sample_period : float
        Simulated time between two recorded pose samples (s).
    pose_period : float
        Wall time between two published pose batches.
    request_lead : float
        How long (wall) before the robot would have to start braking it asks for a zone
        (beyond the two steps it always asks ahead). 0 by default: a held robot's clock waits
        for the grant (``lookback``), so asking late costs nothing, and asking early would
        rank the request before robots that reach their braking points first. A robot that
        lives in wall time (an I/O hook) should ask early, e.g. 0.3 s.
    lookback : float
        How far (wall s, times ``speedup`` in simulated s) the clock of a robot held at a zone
        may fall behind the wall clock, so that a grant given at an earlier scenario time
        (every grant is stamped) is taken at that time, not when it arrives: the hand-over
        then costs the scenario no transport or loop latency (``docs/runtime.md``). 0: off
        (always with a robot I/O hook, whose robot lives in wall time).
    lease, retry, settle, status_period : float
        Zone protocol timing (:class:`~persimon.runtime.ZoneProtocol`).
    deceleration : float
        Braking limit of the reference (m/s²).
    acceleration : float or None
        Restart limit of the reference (m/s²); ``None``: ``deceleration``.
    tracking_margin : float
        The tracking error (m) the zones were inflated for; exceeding it is reported.
    gains : TrackerGains
        Tracker gains and unicycle limits.
    faults : Faults
        Fault injection on outgoing protocol messages.
    forced_stop : (float, float) or None
        A disturbance (fault injection): at simulated time ``t`` the robot brakes at its
        limit to rest and stays at rest ``d`` simulated s, then goes on (``(t, d)``). Before a
        zone it stops short of the stop point; committed or inside, it stops where it is and
        keeps the zone.
    listen, connect : tuple of str
        Zenoh endpoints.
    zenoh_config : str or None
        Zenoh JSON5 configuration file for real networks.
    """

    session: str = "persimon"
    speedup: float = 1.0
    epoch: float | None = None
    wait_start: bool = False
    start_timeout: float = 60.0
    exit_with_parent: bool = False
    duration: float = math.inf
    dt: float = 0.01
    sample_period: float = 0.1
    pose_period: float = 0.05
    request_lead: float = 0.0
    lookback: float = 1.0
    lease: float = 1.0
    retry: float = 0.1
    settle: float = 0.5
    status_period: float = 0.2
    deceleration: float = 1.0
    acceleration: float | None = None
    tracking_margin: float = 0.05
    gains: TrackerGains = field(default_factory=TrackerGains)
    faults: Faults = field(default_factory=Faults)
    forced_stop: tuple[float, float] | None = None
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    zenoh_config: str | None = None

    def __post_init__(self) -> None:
        for name in ("speedup", "dt", "sample_period", "pose_period", "lease", "retry",
                     "settle", "status_period", "deceleration"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                msg = f"agent option {name} must be a finite number > 0 (got {value})"
                raise InputError(msg)
        if not self.duration > 0:  # inf (run until killed) is fine, 0, < 0 and NaN are not
            msg = f"agent option duration must be > 0 s or inf (got {self.duration})"
            raise InputError(msg)
        if self.acceleration is not None and not (math.isfinite(self.acceleration)
                                                  and self.acceleration > 0):
            msg = f"agent option acceleration must be a finite number > 0 (got {self.acceleration})"
            raise InputError(msg)
        for name in ("request_lead", "lookback"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                msg = f"agent option {name} must be a finite number >= 0 s (got {value})"
                raise InputError(msg)
        if self.forced_stop is not None and not (
                len(self.forced_stop) == 2
                and all(math.isfinite(x) and x >= 0 for x in self.forced_stop)):
            msg = ("agent option forced_stop must be (time, duration), two finite numbers "
                   f">= 0 s (got {self.forced_stop})")
            raise InputError(msg)
        if self.retry >= self.lease:
            msg = (f"agent option retry ({self.retry} s) must be shorter than the lease "
                   f"({self.lease} s): grants would expire before they are renewed")
            raise InputError(msg)


@dataclass
class ZoneLeg:
    """The next zone along the path, in unwrapped arc length (m)."""

    zone: int
    stop: float
    entry: float
    exit: float
    stage: str = "ahead"  # ahead, wanting, committed, inside


class Agent:
    """One robot: reference motion with stops, DFL tracking, zone protocol, transport.

    Parameters
    ----------
    name : str
        Robot name.
    path : ClosedPath
        Its path.
    profile : SpeedProfile
        Its speed controller ``v(s)``.
    zones : sequence of Zone
        The zone table (only the zones with this robot matter).
    config : AgentConfig
        Run-time settings.
    start : float
        Initial arc length (m).
    t0 : float
        Simulated time (s) at which the robot is at ``start`` (a restarted agent: now).
    at_rest : bool
        Start from rest and accelerate onto the plan (a restart after a crash).
    model : UnicycleModel or QuadrotorModel, optional
        The platform (default a unicycle); picks the tracker (``runtime._models``).
    """

    def __init__(self, name: str, path: Any, profile: Any, zones: Sequence[Any],
                 config: AgentConfig, start: float = 0.0, *, t0: float = 0.0,
                 at_rest: bool = False, model: Any = None) -> None:
        self.name = name
        self.config = config
        self.path = PathSampler(path)
        self.L = self.path.length
        self.profile = profile
        self.legs = [(z.id, z.member(name)) for z in zones if name in z.names]
        self.inc = time.time_ns()
        self.protocol = ZoneProtocol(
            name, self.inc, {z.id: z.names for z in zones},
            lease_s=config.lease, retry_s=config.retry, settle_s=config.settle,
            status_s=config.status_period)
        self.ref = ReferenceMotion(profile, float(start), config.deceleration,
                                   config.acceleration, t0=t0, at_rest=at_rest)
        tx, ty = self.path.tangent(self.ref.s)
        px, py = self.path.point(self.ref.s)
        self.model = model
        self.tracker = make_tracker(model, px, py, math.atan2(ty, tx), self.ref.sdot,
                                    config.gains)
        self.t = float(t0)
        self.start = float(start)
        # Per lap (counted from the start): time at rest and time lost (delay growth).
        self.lap_wait: list[float] = [0.0]
        self.lap_lost: list[float] = [0.0]
        self._lap_delay0 = self.ref.delay
        self.leg: ZoneLeg | None = None
        self.max_error = 0.0
        # Largest lag (simulated s) of this agent's clock behind the wall clock when it asked
        # for a zone: requests are ranked by when they are sent, so a lagging agent's request
        # can be overtaken by a later one (the waiting bound allows for it).
        self.request_lag = 0.0
        self.entered = 0
        self.wait_time = 0.0
        self.samples: dict[str, list[float]] = {k: [] for k in ("t", "x", "y", "theta", "s",
                                                                "err")}
        self._next_sample = 0.0
        self.transport: Transport | None = None
        self._outbox: list[Any] = []
        self._epoch: float | None = None
        self._target = -math.inf
        # The previous step's (t, s), to place a zone exit inside the step that crossed it.
        self._prev: tuple[float, float] | None = None
        # Scenario time within the coming step at which a stopped reference is released.
        self._release_at: float | None = None
        #: Optional robot I/O hook (e.g. persimon.ros2.Ros2Bridge): ``open(session)`` when the
        #: transport is up, ``on_step(agent, ref, dt)`` before each tracker step, ``close()``.
        self.io: Any = None
        #: Optional on-line estimator (persimon.runtime._estimator.AgentEstimator):
        #: ``on_step(agent)`` after each step; it may replace ``profile`` and ``ref``.
        self.estimator: Any = None
        self._claim_if_inside()

    # ------------------------------------------------------------------ zone geometry

    def _leg(self, zone: int, m: Any, s: float) -> ZoneLeg:
        L = self.L
        d_entry = (m.entry - s) % L
        inside = (s - m.entry) % L < m.exit - m.entry
        entry = s - ((s - m.entry) % L) if inside else s + d_entry
        return ZoneLeg(zone, entry - ((m.entry - m.stop) % L), entry,
                       entry + (m.exit - m.entry))

    def _inside_now(self) -> ZoneLeg | None:
        for zone, m in self.legs:
            if (self.ref.s - m.entry) % self.L < m.exit - m.entry:
                return self._leg(zone, m, self.ref.s)
        return None

    def _next_leg(self) -> ZoneLeg | None:
        best: ZoneLeg | None = None
        for zone, m in self.legs:
            leg = self._leg(zone, m, self.ref.s)
            if leg.entry > self.ref.s and (best is None or leg.entry < best.entry):
                best = leg
        return best

    # ------------------------------------------------------------------ one step

    def _zone_logic(self, now: float) -> None:
        p, ref = self.protocol, self.ref
        if self.leg is None:
            self.leg = self._next_leg()
            if self.leg is None:
                return
        leg = self.leg
        if leg.stage == "ahead":
            v = float(self.profile.speed_at(ref.s))
            # Two steps more than the braking distance: the request is out before the step
            # that reaches the braking point, where a held robot's clock waits for the grant.
            lead = v * v / (2 * ref.a) + v * (self.config.request_lead * self.config.speedup
                                              + 2 * self.config.dt)
            if ref.s >= leg.stop - lead:
                leg.stage = "wanting"
                if math.isfinite(self._target):
                    self.request_lag = max(self.request_lag, self._target - self.t)
                self._outbox += p.want(leg.zone, now)
        if leg.stage == "wanting":
            # Commit at the braking point at the earliest (where the central supervisor's
            # robot asks), so the zone is held from there to the exit, as the waiting bounds
            # assume; the request went out earlier only to have the grants there in time.
            # Commit only with the simulated clock caught up with the wall clock: an agent that
            # lags (a starved process steps in bursts) would otherwise enter at a simulated
            # time earlier than the release it was granted after.
            if self._decision(leg) and self._granted(leg, now):
                leg.stage = "committed"
                self._outbox += p.commit(leg.zone)
                self._commit_token(leg.zone)
                t_g = p.grant_time(leg.zone, now)
                if t_g is not None and t_g > self.t and ref.mode in ("brake", "halt"):
                    self._release_at = t_g  # held until the grant's scenario time
                else:
                    ref.release()
            elif ref.mode not in ("brake", "halt") and ref.s + ref.braking_distance() >= leg.stop:
                # Never past the entry: if the stop point is already behind (the previous zone
                # ended after it), brake harder, to rest half way to the entry at the latest.
                ref.brake_to(leg.stop if ref.s < leg.stop else
                             min(ref.s + ref.braking_distance(), 0.5 * (ref.s + leg.entry)))
        if leg.stage == "committed" and ref.s >= leg.entry:
            leg.stage = "inside"
            self.entered += 1
            self._outbox += p.enter(leg.zone)
        if leg.stage == "inside" and ref.s >= leg.exit:
            t_exit = self.t
            if self._prev is not None and ref.s > self._prev[1]:
                # Where in the last step the exit was crossed (linear in the step).
                t0, s0 = self._prev
                t_exit = t0 + (self.t - t0) * min(1.0, max(0.0, (leg.exit - s0) / (ref.s - s0)))
            self._outbox += p.leave(leg.zone, now, at=t_exit)
            if self.transport is not None:
                self.transport.undeclare(f"inzone{leg.zone}")
            self.leg = None

    def _decision(self, leg: ZoneLeg) -> bool:
        """At (or past) the braking point of the leg's stop point: enter or brake now."""
        ref = self.ref
        return (ref.mode in ("brake", "halt")
                or ref.s + ref.braking_distance() >= leg.stop - 1e-9)

    def _granted(self, leg: ZoneLeg, now: float) -> bool:
        """Every required grant held, and valid in scenario time by the end of this step.

        Stamped grants hold from their scenario time; unstamped ones (older peers) only with
        the simulated clock caught up with the wall clock: an agent that lags (a starved
        process steps in bursts) would otherwise enter at a simulated time earlier than the
        release it was granted after.
        """
        p = self.protocol
        if not p.may_enter(leg.zone, now):
            return False
        t_g = p.grant_time(leg.zone, now)
        if t_g is None:
            return self.t >= self._target - 2 * self.config.dt
        return t_g < self.t + self.config.dt

    def blocked(self, now: float) -> bool:
        """Stopping (or stopped) for a zone whose grants are not all here: until they come,
        nothing this robot does depends on its clock, so the clock may wait for them."""
        leg = self.leg
        return (leg is not None and leg.stage == "wanting" and self._decision(leg)
                and not self.protocol.may_enter(leg.zone, now))

    def _forced_stop(self, now: float) -> None:
        """The ``forced_stop`` disturbance: brake to rest, hold, then go on."""
        assert self.config.forced_stop is not None
        t0, d = self.config.forced_stop
        ref, leg = self.ref, self.leg
        if t0 <= self.t < t0 + d:
            self._release_at = None  # a grant during the stop is taken when it ends
            if ref.mode in ("follow", "accel"):
                target = ref.s + ref.braking_distance()
                if leg is not None and leg.stage in ("ahead", "wanting") and ref.s < leg.stop:
                    target = min(target, leg.stop)
                ref.brake_to(target)
        elif (t0 + d <= self.t < t0 + d + self.config.dt and ref.mode in ("brake", "halt")
              and (leg is None or leg.stage != "wanting" or not self._decision(leg))):
            # Over: go on, unless held at a stop point for a missing grant (the zone logic
            # releases it then).
            ref.release()

    def _claim_if_inside(self) -> None:
        """Started (or restarted) inside a zone: hold it at once, before any message.

        It is there, so it commits without asking and defers every request until it leaves.
        Nobody else can be inside: the runner refuses two robots starting in one zone, and a
        robot that died inside blocks its zone until it is seen again. Asking as a newcomer
        (a late timestamp), or answering a request before claiming, would let a robot
        waiting outside in on top of it.
        """
        p = self.protocol
        here = self._inside_now()
        if here is None:
            # Started moving past the braking point of its next zone: it cannot come to rest
            # at the stop point at its limit (a halt there would be a speed jump no robot
            # drives), so it holds the zone at once too, as the central supervisor grants a
            # free zone to a robot that asks at t = 0. check_starts refuses a start where
            # another robot holds the same zone.
            nxt = self._next_leg()
            if nxt is None or self.ref.s + self.ref.braking_distance() <= nxt.stop + 1e-9:
                return
            nxt.stage = "committed"
            self.leg = nxt
            self._outbox += p.commit(nxt.zone)
            self._commit_token(nxt.zone)
            return
        here.stage = "inside"
        self.leg = here
        self._outbox += p.commit(here.zone)
        self._commit_token(here.zone)
        self._outbox += p.enter(here.zone)
        self.entered += 1

    def _commit_token(self, zone: int) -> None:
        if self.transport is not None:
            k = self.protocol.entries[zone]
            self.transport.declare(f"inzone{zone}",
                                   f"inzone/{zone}/{self.name}/{self.inc}/{k}")

    def step(self, now: float) -> None:
        """Advance the reference, the zone logic and the unicycle by one step ``dt``."""
        dt = self.config.dt
        self._zone_logic(now)
        if self.config.forced_stop is not None:
            self._forced_stop(now)
        self._prev = (self.t, self.ref.s)
        t_r = self._release_at
        if t_r is not None:
            # Released inside the step, at the grant's scenario time.
            self._release_at = None
            first = min(max(t_r - self.t, 0.0), dt)
            if first > 0.0:
                self.ref.advance(first)
            self.ref.release()
            self.ref.advance(dt - first)
        else:
            self.ref.advance(dt)
        self.t += dt
        if self.estimator is not None:
            self.estimator.on_step(self)
        lap = int((self.ref.s - self.start) // self.L)
        while len(self.lap_wait) <= lap:
            self.lap_wait.append(0.0)
            self.lap_lost.append(0.0)
            self._lap_delay0 = self.ref.delay
        if self.ref.mode == "halt":
            self.wait_time += dt
            self.lap_wait[lap] += dt
        self.lap_lost[lap] = self.ref.delay - self._lap_delay0
        r = self.path.reference(self.ref.s, self.ref.sdot, self.ref.sddot)
        if self.io is not None:
            self.io.on_step(self, r, dt)
        self.tracker.step(r, dt)
        err = self.tracker.error(r)
        if err > self.max_error:
            if err > self.config.tracking_margin >= self.max_error:
                log.warning("%s: tracking error %.3f m exceeds the zone margin %.3f m at t = "
                            "%.2f s", self.name, err, self.config.tracking_margin, self.t)
            self.max_error = err
        if self.t >= self._next_sample - 1e-12:
            self._next_sample = self.t + self.config.sample_period
            tr = self.tracker
            for k, v in (("t", self.t), ("x", tr.x), ("y", tr.y), ("theta", tr.theta),
                         ("s", self.ref.s), ("err", err)):
                self.samples[k].append(v)

    # ------------------------------------------------------------------ messages

    def _dispatch(self, now: float) -> None:
        assert self.transport is not None
        for item in self.transport.poll():
            if isinstance(item, LivelinessEvent):
                if item.robot == self.name:
                    continue
                if item.kind == "alive":
                    self.protocol.peer_alive(item.robot, item.inc, item.present, now)
                elif item.zone is not None:
                    self.protocol.inzone_token(item.zone, item.robot, item.inc, item.present,
                                               now, visit=item.visit)
            elif item.type == "start":
                if self._epoch is None:
                    self._epoch = item.epoch
            elif item.type != "pose":
                self._outbox += self.protocol.handle(item, now)

    def _send(self) -> None:
        assert self.transport is not None
        for m in self._outbox:
            self.transport.send(m)
        self._outbox.clear()

    def _publish_pose(self) -> None:
        assert self.transport is not None
        if not self.samples["t"]:
            return
        leg = self.leg
        waiting = (self.protocol.missing(leg.zone, time.time())
                   if leg is not None and leg.stage == "wanting" else [])
        msg = PoseMessage(**self.protocol.envelope(), **self.samples,
                          state=leg.stage if leg else "free",
                          zone=leg.zone if leg else None, laps=int(self.ref.s // self.L),
                          waiting_for=waiting)
        self.transport.send(msg, faulty=False)
        for v in self.samples.values():
            v.clear()

    # ------------------------------------------------------------------ main loop

    def run(self) -> dict[str, Any]:
        """Run until the simulated duration is reached; returns a summary."""
        c = self.config
        self.transport = Transport(c.session, self.name, c.listen, c.connect,
                                   zones=[z for z, _ in self.legs], faults=c.faults,
                                   config_file=c.zenoh_config)
        tr = self.transport
        parent = os.getppid()
        if self.io is not None:
            self.io.open(tr.session)
        try:
            if self.leg is not None and self.leg.stage in ("committed", "inside"):
                self._commit_token(self.leg.zone)  # claimed in __init__, before any message
            tr.declare("alive", f"alive/{self.name}/{self.inc}")
            self._epoch = None if c.wait_start else (time.time() if c.epoch is None else c.epoch)
            deadline = time.time() + c.start_timeout
            while self._epoch is None:
                if time.time() > deadline:
                    msg = (f"agent {self.name}: no start message within {c.start_timeout} s; "
                           f"is the runner of session {c.session!r} reachable?")
                    raise RuntimeFault(msg)
                self._dispatch(time.time())
                self._send()
                time.sleep(0.01)
            epoch = self._epoch
            # Simulated time starts where the wall clock is (a restarted agent joins late).
            now_sim = max(0.0, (time.time() - epoch) * c.speedup)
            if now_sim > self.t + c.dt:
                # A late joiner (a restarted agent): its plan starts where and when it is.
                self.ref = ReferenceMotion(self.profile, self.ref.s, c.deceleration,
                                           c.acceleration, t0=now_sim,
                                           at_rest=self.ref.mode != "follow")
                self._lap_delay0 = self.ref.delay
            self.t = now_sim
            # Outside its zones since it (re)started (a zone it holds: until its exit).
            self.protocol.outside_since = dict.fromkeys(self.protocol.members, self.t)
            self._next_sample = self.t
            last_pose = 0.0
            # A robot held at a zone lets its clock fall this far (simulated s) behind.
            lag = 0.0 if self.io is not None else c.lookback * c.speedup
            while True:
                wall = time.time()
                raw = (wall - epoch) * c.speedup
                target = min(raw, c.duration)
                self._target = target
                # Past the end (plus the look-back, for a grant given just before it) nobody
                # will grant any more: a held robot's clock runs on to the end.
                hold = lag if raw < c.duration + lag else 0.0
                self._dispatch(wall)
                steps = 0
                while steps < 500:
                    limit = target - hold if self.blocked(wall) else target
                    if self.t + c.dt > limit + 1e-9:
                        break
                    self.step(wall)
                    steps += 1
                    if self._outbox:
                        # A release (and its deferred grants) goes out at once, not after the
                        # rest of a catch-up burst: the waiting robot's restart is delayed by
                        # the transport only. Safe: this robot's simulated exit is no later
                        # than the wall clock the receiver will commit at.
                        self._send()
                        tr.flush()
                self.protocol.position = self.ref.s
                self._outbox += self.protocol.tick(wall)
                self._send()
                tr.flush()
                if wall - last_pose >= c.pose_period:
                    last_pose = wall
                    self._publish_pose()
                if self.t + c.dt > c.duration:
                    break
                if c.exit_with_parent and os.getppid() != parent:
                    log.warning("%s: the runner is gone; stopping", self.name)
                    break
                if steps < 500:
                    time.sleep(0.002)
            self._publish_pose()
            return self.summary()
        finally:
            if self.io is not None:
                self.io.close()
            tr.close()
            self.transport = None

    def summary(self) -> dict[str, Any]:
        """Counters of this run (laps, zone entries, waiting time, tracking error)."""
        p = self.protocol
        return {"robot": self.name, "t": self.t, "s": self.ref.s,
                "laps": self.ref.s / self.L, "entered": self.entered,
                "wait_time": self.wait_time, "delay": self.ref.delay,
                "lap_wait": list(self.lap_wait), "lap_lost": list(self.lap_lost),
                "max_tracking_error": self.max_error, "request_lag": self.request_lag,
                "tracking_margin": self.config.tracking_margin,
                "margin_exceeded": self.max_error > self.config.tracking_margin,
                "duplicates": p.duplicates,
                "dropped": self.transport.dropped if self.transport else 0,
                "invalid": self.transport.invalid if self.transport else 0}


def summary_line(summary: dict[str, Any]) -> str:
    """The agent's summary as one JSON line (printed on stdout at the end)."""
    return json.dumps(summary)
