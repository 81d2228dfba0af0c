"""The zone protocol of one agent: a pure state machine (no transport, time passed in).

Ricart–Agrawala mutual exclusion per collision zone, with Lamport timestamps, grants as
leases, retransmission and incarnations. The argument for safety and liveness is in
``docs/runtime.md``; the rules, briefly:

* A robot wanting zone ``z`` sends ``request(z, req, req_ts)`` and retransmits it every
  ``retry_s`` until it commits. It may commit only while it holds, for its current request,
  an unexpired grant (received less than ``lease_s`` ago, from the grantor's current
  incarnation) from every *required* member of ``z``.
* A member grants a request unless it is ``committed``/``inside`` ``z``, or itself wants ``z``
  with priority (smaller ``(req_ts, name)``); otherwise it defers the request and grants it
  when it leaves ``z``. Grants are idempotent, so duplicates and retransmissions are harmless.
* Required members of ``z``: every other member, except a *dead* one (its liveliness token
  gone) that was last known outside ``z``: no in-zone token of it for ``z`` is present,
  ``settle_s`` has passed since its death, and its last status said ``outside``/``wanting``
  for ``z`` after its last visit of ``z`` (the status counts its commits, each in-zone
  token names its visit); or one an operator has cleared. A robot that died inside a zone,
  or about which nothing is known, keeps blocking it.
* A message from an older incarnation of a peer is ignored; a newer incarnation resets what
  was known about the peer (its earlier grants are void).
* Every grant carries a *scenario* time ``at`` from which it holds: the time since which
  the granter has been outside the zone (``outside_since``: its last exit, or its start),
  for a deferred grant the scenario time of the exit it is sent at. The granter stays
  outside until the requester's release (it defers, or its own later request waits for
  it), so the zone is the requester's from ``at`` on. The receiver keeps, per request, the
  earliest stamp of each granter (every copy repeats the same promise) and enters no
  earlier in scenario time than the latest of them (:meth:`ZoneProtocol.grant_time`), so
  exclusion holds in scenario time whatever the transport latency and however far one
  agent's clock lags another's.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from persimon.runtime._messages import (
    ClearMessage,
    GrantMessage,
    ReleaseMessage,
    RequestMessage,
    StatusMessage,
)

__all__ = ["PeerView", "ZoneProtocol"]

_DEDUP = 4096


@dataclass
class PeerView:
    """What one agent knows about one other robot (its current incarnation)."""

    inc: int = -1
    alive: bool = False
    ever_alive: bool = False
    dead_at: float | None = None
    status_seq: int = -1
    zones: dict[int, str] = field(default_factory=dict)
    entries: dict[int, int] = field(default_factory=dict)
    tokens: set[int] = field(default_factory=set)
    max_visit: dict[int, int] = field(default_factory=dict)
    cleared: set[int] = field(default_factory=set)


class ZoneProtocol:
    """Zone mutual exclusion for robot ``me``.

    Parameters
    ----------
    me : str
        This robot's name.
    incarnation : int
        Unique, increasing per start of this robot (e.g. ``time.time_ns()``).
    zones : mapping of int to sequence of str
        Zone id → member names (the zone table); zones without ``me`` are ignored.
    lease_s, retry_s, settle_s, status_s : float
        Grant lease, request retransmission period, death settling time and status heartbeat
        period, in wall seconds.

    Examples
    --------
    Two robots, one zone: ``a`` asks, ``b`` (outside) grants, ``a`` may enter.

    >>> a = ZoneProtocol("a", 1, {0: ("a", "b")})
    >>> b = ZoneProtocol("b", 2, {0: ("a", "b")})
    >>> _ = [p.peer_alive(n, i, True, 0.0) for p, n, i in ((a, "b", 2), (b, "a", 1))]
    >>> req, status = a.want(0, now=0.0)
    >>> [grant] = b.handle(req, now=0.0)
    >>> a.handle(grant, now=0.01), a.may_enter(0, now=0.01)
    ([], True)
    """

    def __init__(
        self,
        me: str,
        incarnation: int,
        zones: Mapping[int, Sequence[str]],
        *,
        lease_s: float = 1.0,
        retry_s: float = 0.1,
        settle_s: float = 0.5,
        status_s: float = 0.2,
    ) -> None:
        self.me = me
        self.inc = int(incarnation)
        self.members = {int(z): tuple(m) for z, m in zones.items() if me in m}
        self.lease_s, self.retry_s = float(lease_s), float(retry_s)
        self.settle_s, self.status_s = float(settle_s), float(status_s)
        self.clock = 0
        self._seq = 0
        self._req_no = 0
        self._status_seq = 0
        self.state: dict[int, str] = dict.fromkeys(self.members, "outside")
        self.entries: dict[int, int] = dict.fromkeys(self.members, 0)
        self.request: dict[int, tuple[int, int]] = {}
        # per zone, per granter: (granter incarnation, receipt wall time, lease, stamp ``at``)
        self.grants: dict[int, dict[str, tuple[int, float, float, float | None]]] = {}
        self.deferred: dict[int, dict[str, tuple[int, int]]] = {z: {} for z in self.members}
        self.peers: dict[str, PeerView] = {
            n: PeerView() for ms in self.members.values() for n in ms if n != me
        }
        self._last_request: dict[int, float] = {}
        self._last_status = -1e300
        self._seen: OrderedDict[str, None] = OrderedDict()
        self.position = 0.0
        #: Per zone, the scenario time (s) since which this robot has been outside it (its
        #: start, then its last exit): the stamp of an immediate grant.
        self.outside_since: dict[int, float] = dict.fromkeys(self.members, 0.0)
        self.duplicates = 0

    # ------------------------------------------------------------------ envelopes

    def envelope(self) -> dict[str, Any]:
        """Envelope fields of a new message (advances the Lamport clock)."""
        self.clock += 1
        self._seq += 1
        return {"sender": self.me, "inc": self.inc, "msg_id": f"{self.me}:{self.inc}:{self._seq}",
                "ts": self.clock}

    def _grant(self, z: int, to: str, to_inc: int, req: int) -> GrantMessage:
        return GrantMessage(**self.envelope(), zone=z, to=to, to_inc=to_inc, req=req,
                            lease_s=self.lease_s, at=max(0.0, self.outside_since[z]))

    def status(self) -> StatusMessage:
        """A status heartbeat now."""
        self._status_seq += 1
        return StatusMessage(**self.envelope(), seq=self._status_seq, zones=dict(self.state),
                             entries=dict(self.entries), s=self.position)

    # ------------------------------------------------------------------ own transitions

    def want(self, z: int, now: float) -> list[Any]:
        """Start wanting zone ``z``; returns the request to send."""
        self._req_no += 1
        self.clock += 1
        self.request[z] = (self._req_no, self.clock)
        self.grants[z] = {}
        self.state[z] = "wanting"
        return [self._request(z, now), self.status()]

    def _request(self, z: int, now: float) -> RequestMessage:
        req, ts = self.request[z]
        self._last_request[z] = now
        return RequestMessage(**self.envelope(), zone=z, req=req, req_ts=ts)

    def required(self, z: int, now: float) -> set[str]:
        """Members of ``z`` whose grant this robot needs now."""
        return {n for n in self.members[z] if n != self.me and not self.excused(n, z, now)}

    def excused(self, name: str, z: int, now: float) -> bool:
        """Whether dead robot ``name`` is known to be outside ``z`` (so it does not block it)."""
        p = self.peers[name]
        if p.alive or p.dead_at is None:
            return False
        if z in p.cleared:
            return True
        if now - p.dead_at < self.settle_s or z in p.tokens:
            return False
        # Its last status must say outside *after* its last visit of z: a status counts the
        # commits (``entries``), the in-zone token names the visit it belongs to. A token that
        # vanished without such a status vanished with the robot, inside.
        return (p.zones.get(z) in ("outside", "wanting")
                and p.entries.get(z, 0) >= p.max_visit.get(z, 0))

    def blocking(self, z: int, now: float) -> list[str]:
        """Dead members of ``z`` that still block it (died inside it, or unknown)."""
        return sorted(n for n in self.required(z, now) if not self.peers[n].alive)

    def missing(self, z: int, now: float) -> list[str]:
        """Required members of ``z`` whose valid grant for the current request is missing."""
        got = self.grants.get(z, {})
        out = []
        for n in sorted(self.required(z, now)):
            g = got.get(n)
            if g is None or g[0] != self.peers[n].inc or now - g[1] >= g[2]:
                out.append(n)
        return out

    def may_enter(self, z: int, now: float) -> bool:
        """Whether every required member has granted the current request within its lease."""
        if self.state.get(z) != "wanting":
            return False
        got = self.grants.get(z, {})
        for n in self.required(z, now):
            g = got.get(n)
            if g is None or g[0] != self.peers[n].inc or now - g[1] >= g[2]:
                return False
        return True

    def grant_time(self, z: int, now: float) -> float | None:
        """Scenario time (s) from which every required grant of the current request holds:
        the latest stamp (``-inf`` with nobody to ask); ``None`` if a grant has no stamp."""
        got = self.grants.get(z, {})
        out = -float("inf")
        for n in self.required(z, now):
            g = got.get(n)
            if g is None:
                continue
            if g[3] is None:
                return None
            out = max(out, g[3])
        return out

    def commit(self, z: int) -> list[Any]:
        """Commit to enter ``z`` (from now on requests for ``z`` are deferred)."""
        self.state[z] = "committed"
        self.entries[z] += 1
        self.grants.pop(z, None)
        return [self.status()]

    def enter(self, z: int) -> list[Any]:
        """Physically inside ``z`` (entered without a request only when started inside it)."""
        self.state[z] = "inside"
        return [self.status()]

    def leave(self, z: int, now: float, at: float | None = None) -> list[Any]:
        """Left ``z`` (at scenario time ``at``, s): grant every deferred request from then on,
        announce the release."""
        self.state[z] = "outside"
        if at is not None:
            self.outside_since[z] = float(at)
        self.request.pop(z, None)
        self.grants.pop(z, None)
        out: list[Any] = [self._grant(z, n, inc, req)
                          for n, (inc, req) in sorted(self.deferred[z].items())]
        self.deferred[z].clear()
        out.append(ReleaseMessage(**self.envelope(), zone=z))
        out.append(self.status())
        return out

    def tick(self, now: float) -> list[Any]:
        """Retransmit pending requests and send the heartbeat when due."""
        out: list[Any] = []
        for z, st in self.state.items():
            if st == "wanting" and now - self._last_request.get(z, -1e300) >= self.retry_s:
                out.append(self._request(z, now))
        if now - self._last_status >= self.status_s:
            self._last_status = now
            out.append(self.status())
        return out

    # ------------------------------------------------------------------ peers

    def peer_alive(self, name: str, inc: int, alive: bool, now: float) -> None:
        """A liveliness token ``alive/<name>/<inc>`` appeared (``alive``) or vanished."""
        p = self.peers.get(name)
        if p is None or inc < p.inc:
            return
        if inc > p.inc:
            self._new_incarnation(name, inc)
            p = self.peers[name]
        if alive:
            p.alive, p.ever_alive, p.dead_at = True, True, None
            p.cleared.clear()
        elif p.alive or p.dead_at is None:
            p.alive, p.dead_at = False, now

    def inzone_token(self, z: int, name: str, inc: int, present: bool, now: float,
                     visit: int = 1) -> None:
        """A liveliness token ``inzone/<z>/<name>/<inc>/<visit>`` appeared or vanished."""
        p = self.peers.get(name)
        if p is None or z not in self.members or inc < p.inc:
            return
        if inc > p.inc:
            self._new_incarnation(name, inc)
            p = self.peers[name]
        p.max_visit[z] = max(p.max_visit.get(z, 0), int(visit))
        if present:
            p.tokens.add(z)
        else:
            p.tokens.discard(z)

    def _new_incarnation(self, name: str, inc: int) -> None:
        # A restarted robot knows nothing of what its previous life granted or asked for.
        self.peers[name] = PeerView(inc=inc, alive=True, ever_alive=True)
        for z in self.members:
            self.grants.get(z, {}).pop(name, None)
            self.deferred[z].pop(name, None)

    # ------------------------------------------------------------------ messages

    def handle(self, msg: Any, now: float) -> list[Any]:
        """Process one received message; returns the messages to send in reply."""
        if msg.sender == self.me and msg.inc == self.inc:
            return []
        if msg.msg_id in self._seen:
            self.duplicates += 1
            return []
        self._seen[msg.msg_id] = None
        if len(self._seen) > _DEDUP:
            self._seen.popitem(last=False)
        self.clock = max(self.clock, msg.ts) + 1
        if isinstance(msg, ClearMessage):
            p = self.peers.get(msg.robot)
            if p is not None and not p.alive and msg.zone in self.members:
                p.cleared.add(msg.zone)
            return []
        p = self.peers.get(msg.sender)
        if p is None or msg.inc < p.inc:
            return []
        if msg.inc > p.inc:
            self._new_incarnation(msg.sender, msg.inc)
            p = self.peers[msg.sender]
        if isinstance(msg, StatusMessage):
            if msg.seq > p.status_seq:
                p.status_seq, p.zones = msg.seq, {int(k): v for k, v in msg.zones.items()}
                p.entries = {int(k): int(v) for k, v in msg.entries.items()}
            return []
        if isinstance(msg, RequestMessage):
            return self._on_request(msg)
        if isinstance(msg, GrantMessage):
            z = msg.zone
            if (msg.to == self.me and msg.to_inc == self.inc and self.state.get(z) == "wanting"
                    and self.request[z][0] == msg.req):
                old = self.grants[z].get(msg.sender)
                at = msg.at
                if old is not None and old[0] == msg.inc and old[3] is not None and at is not None:
                    at = min(at, old[3])  # every copy repeats the first promise
                self.grants[z][msg.sender] = (msg.inc, now, msg.lease_s, at)
            return []
        return []

    def _on_request(self, msg: RequestMessage) -> list[Any]:
        z = msg.zone
        if z not in self.members or msg.sender not in self.members[z]:
            return []
        st = self.state[z]
        mine = self.request.get(z)
        defer = st in ("committed", "inside") or (
            st == "wanting" and mine is not None and (mine[1], self.me) < (msg.req_ts, msg.sender)
        )
        if defer:
            self.deferred[z][msg.sender] = (msg.inc, msg.req)
            return []
        return [self._grant(z, msg.sender, msg.inc, msg.req)]
