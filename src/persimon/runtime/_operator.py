"""Operator commands sent into a running session."""

from __future__ import annotations

import time
import uuid
from collections.abc import Sequence

from persimon.errors import InputError, RuntimeFault
from persimon.runtime._messages import ClearMessage
from persimon.runtime._transport import LivelinessEvent, Transport

__all__ = ["clear_zone"]


def clear_zone(session: str, zone: int, robot: str, connect: Sequence[str], *,
               repeat: int = 5, listen: Sequence[str] = (), settle: float = 0.5) -> None:
    """Tell every agent of ``session`` that dead robot ``robot`` no longer blocks ``zone``.

    The command is sent ``repeat`` times (it is idempotent) after ``settle`` wall seconds for
    the connections to come up. Agents ignore it for a robot they see alive: a live robot
    speaks for itself.

    Raises :class:`~persimon.errors.RuntimeFault` (exit 6) when no agent of the session is
    seen (its liveliness token) within ``settle`` plus 2 s: nobody would receive the command.
    """
    if not connect:
        msg = "clear-zone needs at least one --connect endpoint of an agent of the session"
        raise InputError(msg)
    # Checked before any session opens (a negative zone was a pydantic traceback).
    if isinstance(zone, bool) or not isinstance(zone, int) or zone < 0:
        msg = f"clear-zone --zone must be a zone id >= 0 from the zone table (got {zone!r})"
        raise InputError(msg)
    if repeat < 1 or repeat > 1000:
        msg = f"clear-zone --repeat must be in 1..1000 (got {repeat})"
        raise InputError(msg)
    if not robot.strip():
        msg = "clear-zone --robot must name the dead robot (got an empty name)"
        raise InputError(msg)
    tr = Transport(session, "operator", list(listen), list(connect))
    try:
        time.sleep(settle)
        deadline = time.monotonic() + 2.0
        seen: set[str] = set()
        while not seen and time.monotonic() < deadline:
            seen |= {ev.robot for ev in tr.poll()
                     if isinstance(ev, LivelinessEvent) and ev.kind == "alive" and ev.present}
            if not seen:
                time.sleep(0.05)
        if not seen:
            msg = (f"no agent acknowledged: none of session {session!r} was seen at "
                   f"{', '.join(connect)}, so nothing was cleared; check --connect and --session")
            raise RuntimeFault(msg)
        op = uuid.uuid4().hex[:8]
        for k in range(repeat):
            tr.send(ClearMessage(sender="operator", inc=0, msg_id=f"operator:{op}:{k}", ts=0,
                                 zone=zone, robot=robot), faulty=False)
            time.sleep(0.1)
    finally:
        tr.close()
