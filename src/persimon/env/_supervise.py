"""The stop-and-go supervisor online: requests and releases as the robots reach them.

The same rules as :mod:`persimon.avoidance` (first come, first served): a robot reaching the
stop point of a zone is granted it at once if the zone is free, otherwise it stops exactly
there and waits in the zone's queue; at the zone's exit it releases the zone and the first
robot in the queue restarts at once. Releases come before requests at equal times; the
queue key is the request time, then the unimpeded arrival at the entry, then scenario order.
Unlike :func:`~persimon.avoidance.supervise`, the speeds are not known in advance (they are
the agents' actions), so the events are processed as the environment reaches them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from persimon.errors import ScenarioError

__all__ = ["RELEASE", "REQUEST", "OnlineSupervisor", "supervise_instant"]

RELEASE, REQUEST = 0, 1


@dataclass
class _Zone:
    holder: int | None = None
    queue: list[tuple[tuple[float, float, int], int]] = field(default_factory=list)


class OnlineSupervisor:
    """Zone holders, queues and who waits, for robots in scenario order."""

    def __init__(self, zones: Sequence[Any], names: Sequence[str],
                 lengths: Sequence[float]) -> None:
        self.names = tuple(names)
        index = {n: i for i, n in enumerate(self.names)}
        self.lengths = [float(x) for x in lengths]
        #: Per robot: (in-lap position, kind, zone id) of its zone events.
        self.events: list[list[tuple[float, int, int]]] = [[] for _ in self.names]
        self.members: dict[tuple[int, int], Any] = {}
        for z in zones:
            for m in z.members:
                r = index[m.name]
                L = self.lengths[r]
                self.members[(z.id, r)] = m
                self.events[r].append((float(m.stop) % L, REQUEST, int(z.id)))
                self.events[r].append((float(m.exit) % L, RELEASE, int(z.id)))
        self.zone_ids = tuple(int(z.id) for z in zones)
        self.reset_state()

    def reset_state(self) -> None:
        """No zone held, nobody waiting."""
        self.zones = {z: _Zone() for z in self.zone_ids}
        self.waiting: list[int | None] = [None] * len(self.names)
        self.wait_time = [0.0] * len(self.names)
        self.waits = [0] * len(self.names)

    def start(self, starts: Sequence[float], speeds: Sequence[float]) -> None:
        """Robots starting inside a zone hold it; between its stop point and entry they
        request it at t = 0 (in key order); an event exactly at the start fires at t = 0."""
        self.reset_state()
        initial: list[tuple[int, int]] = []
        at_start: list[tuple[int, int, int]] = []
        for (zid, r), m in self.members.items():
            L = self.lengths[r]
            s0 = float(starts[r])
            delta = (s0 - m.stop) % L
            a = (m.entry - m.stop) % L
            e = a + (m.exit - m.entry)
            if a <= delta < e:
                st = self.zones[zid]
                if st.holder is not None:
                    msg = (f"robots {self.names[st.holder]!r} and {self.names[r]!r} both start "
                           f"inside zone {zid}; move one start outside it")
                    raise ScenarioError(msg)
                st.holder = r
            elif 0 < delta < a:
                initial.append((r, zid))
            for pos, kind, z in self.events[r]:
                if pos == s0 % L and z == zid:
                    at_start.append((kind, r, zid))
        initial.sort(key=lambda rz: self._key(rz[0], rz[1], 0.0, float(starts[rz[0]]),
                                              float(speeds[rz[0]])))
        for r, zid in initial:
            self.request(r, zid, 0.0, float(starts[r]), float(speeds[r]))
        for kind, r, zid in sorted(set(at_start)):
            if kind == RELEASE:
                self.release(r, zid)
            else:
                self.request(r, zid, 0.0, float(starts[r]), float(speeds[r]))

    def _key(self, r: int, zid: int, t: float, s: float, v: float) -> tuple[float, float, int]:
        m = self.members[(zid, r)]
        ahead = ((m.entry - s) % self.lengths[r]) / v if v > 0 else float("inf")
        return (t, t + ahead, r)

    def request(self, r: int, zid: int, t: float, s: float, v: float) -> None:
        """Robot ``r`` reaches the stop point of ``zid`` at time ``t``, position ``s``."""
        st = self.zones[zid]
        if st.holder is None or st.holder == r:
            st.holder = r
            return
        self.waiting[r] = zid
        self.waits[r] += 1
        st.queue.append((self._key(r, zid, t, s, v), r))

    def release(self, r: int, zid: int) -> None:
        """Robot ``r`` leaves ``zid``: the first robot in its queue is granted it."""
        st = self.zones[zid]
        if st.holder != r:
            return
        st.holder = None
        if st.queue:
            st.queue.sort()
            _, w = st.queue.pop(0)
            st.holder = w
            self.waiting[w] = None


def supervise_instant(scenario: Any, profiles: Any, duration: float, **kw: Any) -> Any:
    """:func:`persimon.avoidance.supervise` with instantaneous stops, the model this
    environment runs online: the robot stops exactly at the stop point and restarts at
    once (``braking=None`` where ``supervise`` also models braking and restart ramps)."""
    import inspect

    from persimon.avoidance import supervise

    if "braking" in inspect.signature(supervise).parameters:
        kw.setdefault("braking", None)
    return supervise(scenario, profiles, duration, **kw)
