"""The monitor: records poses, the field from actual poses, separations and zone events.

It is a passive Zenoh peer: it subscribes to pose batches, status heartbeats, zone messages
and liveliness tokens, never publishes, and writes a JSON-lines log (record types in
``docs/runtime.md``). The field is integrated from the reported poses with
:class:`~persimon.runtime._field.FieldIntegrator`.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from persimon._io import to_jsonable
from persimon.runtime._drift import PhaseDrift
from persimon.runtime._field import FieldIntegrator, Track
from persimon.runtime._transport import LivelinessEvent, Transport

__all__ = ["LOG_FORMAT", "Monitor", "clearance_matrix"]

#: ``format`` of the header record of a runtime log; ``version`` is bumped on any change.
LOG_FORMAT = "persimon-runtime-log"
LOG_VERSION = 1

#: Longest gap (simulated s) between two pose samples of one incarnation that is still
#: interpolated; agents sample every 0.1 s and pose batches travel reliably, so a longer gap
#: means the agent was gone.
MAX_GAP = 1.0


def clearance_matrix(scenario: Any) -> np.ndarray:
    """``body_r + body_r' + safety_distance`` (m) for every robot pair, shape (R, R).

    0 for a pair whose exclusion volumes are vertically apart (a quadrotor flying above the
    other robot's extent: ``|h − h'| >= hh + hh'``, the zone table's rule), which may pass
    over each other in the plane.
    """
    robots = scenario.robots
    b = np.array([float(r.body_radius) for r in robots])
    out: np.ndarray = b[:, None] + b[None, :] + float(scenario.avoidance.safety_distance)
    hs = []
    for r in robots:
        m = getattr(r, "model", None)
        hs.append((0.0, float(r.body_radius)) if m is None
                  else (float(m.altitude), float(m.half_height(r.body_radius))))
    for i, (h, hh) in enumerate(hs):
        for j, (h2, hh2) in enumerate(hs):
            if abs(h - h2) >= hh + hh2:
                out[i, j] = 0.0
    np.fill_diagonal(out, 0.0)
    return out


class Monitor:
    """Passive observer of a run.

    Parameters
    ----------
    scenario : Scenario
        The scenario (points, footprints, consumption, bodies).
    zones : sequence of Zone
        The zone table the agents use (logged, and used to name zone events).
    transport : Transport
        An open transport that receives poses (``poses=True``).
    log : text file, optional
        Where to write the JSON-lines records.
    speedup, epoch, duration : float
        Simulated time is ``(wall − epoch) × speedup``; the run lasts ``duration`` simulated s.
        ``epoch`` may be ``None`` until the run starts (:meth:`set_epoch`).
    dt : float
        Field integration step (simulated s).
    header : dict, optional
        Extra keys for the header record.
    lag : float
        Wall seconds the field integration stays behind the wall clock (> the agents'
        look-back, whose held robots' samples come that late).
    plans : mapping of robot name to Trajectory, optional
        A synchronised plan's motion from scenario time 0 (``synchronised_plans``): the
        monitor then reports every robot's phase drift against it (``_drift.py``).
    """

    def __init__(self, scenario: Any, zones: Sequence[Any], transport: Transport, *,
                 log: IO[str] | None, speedup: float, epoch: float | None, duration: float,
                 dt: float = 0.05, header: dict[str, Any] | None = None,
                 plans: Any = None, lag: float = 0.5) -> None:
        from persimon.avoidance import zones_to_json

        self.scenario = scenario
        self.names = [r.name for r in scenario.robots]
        self.index = {n: i for i, n in enumerate(self.names)}
        self.transport = transport
        self.log = log
        self.speedup, self.duration = float(speedup), float(duration)
        self.epoch: float | None = None
        self.tracks = [Track() for _ in self.names]
        consumption = np.stack([np.asarray(r.consumption, dtype=np.float64)
                                for r in scenario.robots])
        self.field = FieldIntegrator(scenario.points.xy, scenario.points.production,
                                     consumption,
                                     [float(r.footprint_radius) for r in scenario.robots],
                                     dt=dt, max_gap=MAX_GAP)
        self.clearance = clearance_matrix(scenario)
        self.alive: dict[str, bool] = dict.fromkeys(self.names, False)
        self.state: dict[str, str] = dict.fromkeys(self.names, "-")
        self.zone: dict[str, int | None] = dict.fromkeys(self.names, None)
        self.laps: dict[str, int] = dict.fromkeys(self.names, 0)
        self.waiting_for: dict[str, list[str]] = {n: [] for n in self.names}
        self.max_err: dict[str, float] = dict.fromkeys(self.names, 0.0)
        self.last_t: dict[str, float] = dict.fromkeys(self.names, -math.inf)
        self.occupancy: dict[int, set[str]] = {z.id: set() for z in zones}
        self.events: list[dict[str, Any]] = []
        self.drift = PhaseDrift(plans) if plans else None
        self.lag = float(lag)
        self._written_field = 1
        self.write({"type": "header", "format": LOG_FORMAT, "version": LOG_VERSION,
                    "robots": self.names, "speedup": self.speedup,
                    "duration": self.duration, "dt": dt,
                    "clearance": [{"robots": [a, b], "distance": float(self.clearance[i, j])}
                                  for i, a in enumerate(self.names)
                                  for j, b in enumerate(self.names) if i < j],
                    "zones": zones_to_json(zones), **(header or {})})
        if epoch is not None:
            self.set_epoch(epoch)

    def set_epoch(self, epoch: float) -> None:
        """Simulated time 0 is wall time ``epoch`` (logged as a ``start`` record)."""
        self.epoch = float(epoch)
        self.write({"type": "start", "epoch": self.epoch})

    # ------------------------------------------------------------------ log

    def write(self, record: dict[str, Any]) -> None:
        """Append one record to the log."""
        if self.log is not None:
            self.log.write(json.dumps(to_jsonable(record), allow_nan=False) + "\n")

    def sim_time(self, wall: float | None = None) -> float:
        """Simulated time now (s)."""
        if self.epoch is None:
            return 0.0
        return ((time.time() if wall is None else wall) - self.epoch) * self.speedup

    def _event(self, what: str, robot: str, **kw: Any) -> None:
        rec = {"type": "event", "t": self.sim_time(), "wall": time.time(), "what": what,
               "robot": robot, **kw}
        self.events.append(rec)
        self.write(rec)

    # ------------------------------------------------------------------ receive

    def poll(self) -> None:
        """Process what arrived; integrate the field up to a safe lag behind now."""
        for item in self.transport.poll():
            if isinstance(item, LivelinessEvent):
                self._liveliness(item)
            elif item.type == "pose":
                self._pose(item)
            elif item.type in ("release", "clear"):
                self._event(item.type, item.sender,
                            zone=item.zone, **({"cleared": item.robot}
                                               if item.type == "clear" else {}))
        # Pose batches arrive every ~0.05 wall s, a held robot's up to its look-back later:
        # the lag leaves every live robot's samples in place before the field is integrated.
        if self.epoch is not None:
            self.advance(min(self.sim_time() - self.lag * self.speedup, self.duration))
        if self.log is not None:
            self.log.flush()

    def advance(self, t_to: float) -> None:
        """Integrate the field (and separations) up to simulated time ``t_to``."""
        if t_to > self.field.t:
            self.field.advance(t_to, self.tracks)
            f = self.field
            if len(f.times) > self._written_field:
                self.write({"type": "field", "t": f.times[self._written_field:],
                            "max_field": f.max_field[self._written_field:]})
                self._written_field = len(f.times)

    def _liveliness(self, ev: LivelinessEvent) -> None:
        if ev.robot not in self.index:
            return
        if ev.kind == "alive":
            self.alive[ev.robot] = ev.present
            self._event("alive" if ev.present else "dead", ev.robot, inc=ev.inc)
        elif ev.zone is not None:
            occ = self.occupancy.setdefault(ev.zone, set())
            (occ.add if ev.present else occ.discard)(ev.robot)
            self._event("inzone" if ev.present else "outzone", ev.robot, zone=ev.zone,
                        inc=ev.inc)

    def _pose(self, m: Any) -> None:
        name = m.sender
        if name not in self.index:
            return
        self.tracks[self.index[name]].extend(m.t, m.x, m.y, m.s, seg=m.inc)
        self.state[name], self.zone[name], self.laps[name] = m.state, m.zone, m.laps
        self.waiting_for[name] = list(m.waiting_for)
        if m.err:
            self.max_err[name] = max(self.max_err[name], max(m.err))
        if m.t:
            self.last_t[name] = m.t[-1]
        extra = {} if self.drift is None else {"drift": self.drift.update(name, m.t, m.s)}
        self.write({"type": "pose", "robot": name, "inc": m.inc, "t": m.t, "x": m.x, "y": m.y,
                    "theta": m.theta, "s": m.s, "err": m.err, "state": m.state,
                    "zone": m.zone, "laps": m.laps, "waiting_for": m.waiting_for, **extra})

    # ------------------------------------------------------------------ results

    def min_separation(self) -> dict[str, Any]:
        """Smallest centre distance per robot pair (m), with its clearance and margin."""
        out = {}
        md = self.field.min_distance
        for i, a in enumerate(self.names):
            for j in range(i + 1, len(self.names)):
                d = float(md[i, j])
                out[f"{a}-{self.names[j]}"] = {
                    "distance": None if not math.isfinite(d) else d,
                    "clearance": float(self.clearance[i, j]),
                    "time": None if not math.isfinite(d) else float(
                        self.field.min_distance_time[i, j])}
        return out

    def collisions(self) -> list[str]:
        """Pairs that came closer than their clearance."""
        return [k for k, v in self.min_separation().items()
                if v["distance"] is not None and v["distance"] < v["clearance"]]

    def summary(self) -> dict[str, Any]:
        """The summary record: field peaks, separations, laps, tracking errors."""
        f = self.field
        return {"type": "summary", "duration": f.t, "peak_field": f.peak_field,
                "final_field": f.Z, "peak_per_point": f.peak,
                "min_separation": self.min_separation(), "collisions": self.collisions(),
                "laps": dict(self.laps), "max_tracking_error": dict(self.max_err),
                "phase_drift": None if self.drift is None else self.drift.summary()}

    def table(self) -> Any:
        """A rich table of the live state (robots, zones, field, separations)."""
        from rich.table import Table

        t = Table(title=f"persimon run — t = {self.sim_time():.1f} s of {self.duration:g} s, "
                        f"max field {self.field.max_field[-1]:.3g} "
                        f"(peak {self.field.peak_field:.3g})")
        for col in ("robot", "alive", "laps", "state", "zone", "waiting for",
                    "max tracking err (m)"):
            t.add_column(col)
        for n in self.names:
            t.add_row(n, "yes" if self.alive[n] else "NO", str(self.laps[n]), self.state[n],
                      "-" if self.zone[n] is None else str(self.zone[n]),
                      ", ".join(self.waiting_for[n]) or "-", f"{self.max_err[n]:.3f}")
        seps = ", ".join(f"{k} {v['distance']:.2f}/{v['clearance']:.2f} m"
                         for k, v in self.min_separation().items() if v["distance"] is not None)
        t.caption = f"min separation / clearance: {seps or '-'}"
        return t


def read_log(path: str | Path) -> list[dict[str, Any]]:
    """All records of a runtime log (JSON lines)."""
    with Path(path).open(encoding="utf-8") as fh:
        return [json.loads(line) for line in fh if line.strip()]
