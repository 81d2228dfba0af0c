"""Zenoh transport of the runtime: peer-to-peer sessions, key expressions, fault injection.

Every process (agent or monitor) opens one Zenoh session in ``peer`` mode that listens on its
own endpoint and connects to the endpoints of the others; multicast scouting is off, so by
default nothing leaves the loopback interface. Key expressions (``<ns>`` is
``persimon/<session>``)::

    <ns>/zone/<zone>/<type>/<robot>      request, grant, release of zone <zone>
    <ns>/status/<robot>                   heartbeats
    <ns>/pose/<robot>                     pose batches (for the monitor only)
    <ns>/clear                            operator commands
    <ns>/start                            the runner's start signal (epoch)
    <ns>/alive/<robot>/<inc>              liveliness token: the agent process is up
    <ns>/inzone/<zone>/<robot>/<inc>/<k>  liveliness token: the robot is committed to / inside
                                          the zone, on its k-th visit (k = 1, 2, ...)

Received samples are parsed and validated off the Zenoh callback thread's hands: the callback
only queues raw bytes; :meth:`Transport.poll` validates them in the caller's thread.
"""

from __future__ import annotations

import heapq
import json
import logging
import math
import queue
import random
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from persimon.errors import InputError, RuntimeFault
from persimon.runtime._messages import encode, parse_message

__all__ = ["Faults", "LivelinessEvent", "Transport", "zenoh_config", "zenoh_reason"]

log = logging.getLogger("persimon.runtime")


@dataclass(frozen=True)
class Faults:
    """Injected faults on outgoing protocol messages (not on liveliness, not on poses).

    Attributes
    ----------
    drop : float
        Probability of dropping a message, in [0, 1).
    duplicate : float
        Probability of sending a message twice, in [0, 1].
    delay : float
        Each message is held back a uniform random time in ``[0, delay]`` wall seconds.
    seed : int
        Seed of the fault generator (the same seed gives the same faults).
    """

    drop: float = 0.0
    duplicate: float = 0.0
    delay: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        # A probability of 2 used to be accepted and acted on as "always".
        if not 0 <= self.drop < 1:
            msg = f"fault injection drop must be a probability in [0, 1) (got {self.drop})"
            raise InputError(msg)
        if not 0 <= self.duplicate <= 1:
            msg = (f"fault injection duplicate must be a probability in [0, 1] "
                   f"(got {self.duplicate})")
            raise InputError(msg)
        if not (math.isfinite(self.delay) and self.delay >= 0):
            msg = f"fault injection delay must be a finite time >= 0 s (got {self.delay})"
            raise InputError(msg)

    @property
    def active(self) -> bool:
        """Whether any fault is injected."""
        return self.drop > 0 or self.duplicate > 0 or self.delay > 0


@dataclass(frozen=True)
class LivelinessEvent:
    """A liveliness token appeared (``present``) or vanished."""

    kind: str  # "alive" or "inzone"
    robot: str
    inc: int
    present: bool
    zone: int | None = None
    visit: int = 0


def zenoh_config(listen: Sequence[str], connect: Sequence[str],
                 config_file: str | None = None) -> Any:
    """A Zenoh peer configuration: ``listen`` and ``connect`` endpoints, no multicast scouting.

    ``config_file`` (JSON5) is loaded first when given; the endpoints then override it.
    """
    import zenoh

    try:
        conf = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    except Exception as e:  # zenoh's ZError: a file that is not a Zenoh JSON5 configuration
        msg = f"--zenoh-config {config_file}: not a valid Zenoh configuration ({zenoh_reason(e)})"
        raise InputError(msg) from None
    conf.insert_json5("mode", json.dumps("peer"))
    for key, eps in (("listen", listen), ("connect", connect)):
        try:
            conf.insert_json5(f"{key}/endpoints", json.dumps(list(eps)))
        except Exception as e:  # a malformed endpoint: the user's input
            msg = f"--{key} {list(eps)}: not valid Zenoh endpoints ({zenoh_reason(e)})"
            raise InputError(msg) from None
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf


def zenoh_reason(e: BaseException) -> str:
    """Zenoh's error text without its Rust source locations and debug wrappers."""
    text = " ".join(str(e).split())
    text = re.sub(r"\s*at /\S+?\.rs:\d+(?::\d+)?\.?", "", text)
    m = re.search(r'msg: "([^"]*)"', text)
    if m:
        text = m.group(1)
    return text.strip() or type(e).__name__


class Transport:
    """One Zenoh session with the runtime's key expressions.

    Parameters
    ----------
    session : str
        Session name (the ``<session>`` part of every key): runs with different sessions
        never see each other's messages.
    me : str
        The robot name of this process (``"monitor"`` or ``"operator"`` for the others).
    listen, connect : sequence of str
        Zenoh endpoints, e.g. ``"tcp/127.0.0.1:7447"``.
    zones : sequence of int, optional
        Zones whose messages to receive (``None``: all of them).
    poses : bool
        Whether to receive pose batches (the monitor does, agents do not).
    faults : Faults, optional
        Fault injection on sent protocol messages.
    config_file : str, optional
        A Zenoh JSON5 configuration to start from (real networks).
    """

    def __init__(
        self,
        session: str,
        me: str,
        listen: Sequence[str],
        connect: Sequence[str],
        *,
        zones: Sequence[int] | None = None,
        poses: bool = False,
        faults: Faults | None = None,
        config_file: str | None = None,
    ) -> None:
        import zenoh

        self.ns = f"persimon/{session}"
        self.me = me
        self.faults = faults or Faults()
        self._rng = random.Random(self.faults.seed)
        self._inbox: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()
        self._delayed: list[tuple[float, int, str, bytes]] = []
        self._n = 0
        self.sent = self.dropped = self.invalid = 0
        conf = zenoh_config(listen, connect, config_file)
        try:
            self.session = zenoh.open(conf)
        except Exception as e:  # zenoh raises its own ZError, e.g. for a port in use
            msg = (f"cannot open a Zenoh session for {me} (listen {list(listen)}, connect "
                   f"{list(connect)}): {zenoh_reason(e)}; check that the port is free and the "
                   "endpoints valid")
            raise RuntimeFault(msg) from None
        self._subs: list[Any] = []
        self._tokens: dict[str, Any] = {}

        def raw(sample: Any) -> None:
            self._inbox.put(("msg", sample.payload.to_bytes()))

        def live(sample: Any) -> None:
            self._inbox.put(("live", (str(sample.key_expr),
                                      sample.kind == zenoh.SampleKind.PUT)))

        keys = [f"{self.ns}/status/*", f"{self.ns}/clear", f"{self.ns}/start"]
        keys += [f"{self.ns}/zone/**"] if zones is None else [
            f"{self.ns}/zone/{z}/**" for z in zones]
        if poses:
            keys.append(f"{self.ns}/pose/*")
        for k in keys:
            self._subs.append(self.session.declare_subscriber(k, raw))
        lv = self.session.liveliness()
        self._subs.append(lv.declare_subscriber(f"{self.ns}/alive/**", live, history=True))
        self._subs.append(lv.declare_subscriber(f"{self.ns}/inzone/**", live, history=True))

    # ------------------------------------------------------------------ sending

    def key_for(self, msg: Any) -> str:
        """The key expression a message is published on."""
        kind = msg.type
        if kind in ("request", "grant", "release"):
            return f"{self.ns}/zone/{msg.zone}/{kind}/{msg.sender}"
        if kind in ("clear", "start"):
            return f"{self.ns}/{kind}"
        return f"{self.ns}/{kind}/{msg.sender}"

    def send(self, msg: BaseModel, *, faulty: bool = True) -> None:
        """Publish ``msg`` (through the fault injector unless ``faulty`` is false)."""
        key, data = self.key_for(msg), encode(msg)
        if not (faulty and self.faults.active):
            self._put(key, data)
            return
        f = self.faults
        if self._rng.random() < f.drop:
            self.dropped += 1
            return
        copies = 2 if self._rng.random() < f.duplicate else 1
        for _ in range(copies):
            hold = self._rng.uniform(0.0, f.delay) if f.delay > 0 else 0.0
            if hold <= 0:
                self._put(key, data)
            else:
                self._n += 1
                heapq.heappush(self._delayed, (time.monotonic() + hold, self._n, key, data))

    def _put(self, key: str, data: bytes) -> None:
        self.sent += 1
        self.session.put(key, data)

    def flush(self) -> None:
        """Send the delayed messages that are due."""
        now = time.monotonic()
        while self._delayed and self._delayed[0][0] <= now:
            _, _, key, data = heapq.heappop(self._delayed)
            self._put(key, data)

    # ------------------------------------------------------------------ receiving

    def poll(self) -> list[Any]:
        """Validated messages and :class:`LivelinessEvent` received since the last call."""
        out: list[Any] = []
        while True:
            try:
                kind, item = self._inbox.get_nowait()
            except queue.Empty:
                return out
            if kind == "msg":
                m = parse_message(item)
                if m is None:
                    self.invalid += 1
                    log.warning("%s: dropped an invalid message: %.200r", self.me, item)
                else:
                    out.append(m)
            else:
                ev = self._liveliness(*item)
                if ev is not None:
                    out.append(ev)

    def _liveliness(self, key: str, present: bool) -> LivelinessEvent | None:
        parts = key[len(self.ns) + 1:].split("/")
        try:
            if parts[0] == "alive" and len(parts) == 3:
                return LivelinessEvent("alive", parts[1], int(parts[2]), present)
            if parts[0] == "inzone" and len(parts) == 5:
                return LivelinessEvent("inzone", parts[2], int(parts[3]), present,
                                       zone=int(parts[1]), visit=int(parts[4]))
        except ValueError:
            pass
        log.warning("%s: ignored a liveliness token with an unknown key %r", self.me, key)
        return None

    # ------------------------------------------------------------------ tokens

    def declare(self, name: str, key: str) -> None:
        """Declare liveliness token ``<ns>/<key>`` under the local handle ``name``."""
        if name not in self._tokens:
            self._tokens[name] = self.session.liveliness().declare_token(f"{self.ns}/{key}")

    def undeclare(self, name: str) -> None:
        """Undeclare the token declared under ``name`` (no-op if there is none)."""
        tok = self._tokens.pop(name, None)
        if tok is not None:
            tok.undeclare()

    def close(self) -> None:
        """Send what is still delayed, then close the session."""
        for _, _, key, data in sorted(self._delayed):
            self._put(key, data)
        self._delayed.clear()
        for tok in list(self._tokens):
            self.undeclare(tok)
        self.session.close()  # type: ignore[no-untyped-call]
