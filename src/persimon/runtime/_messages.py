"""Wire messages of the runtime, version 1 (documented in ``docs/runtime.md``).

Every message is one UTF-8 JSON object with a common envelope::

    {"v": 1, "type": "...", "from": "robot name", "inc": incarnation, "msg_id": "...",
     "ts": lamport clock, ...payload}

and is validated with pydantic on receipt: an invalid message (bad JSON, unknown version or
type, missing or ill-typed field) is dropped by :func:`parse_message`, which returns ``None``
and never raises, so one faulty peer cannot crash another.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

__all__ = [
    "PROTOCOL_VERSION",
    "ClearMessage",
    "GrantMessage",
    "Message",
    "PoseMessage",
    "ReleaseMessage",
    "RequestMessage",
    "StartMessage",
    "StatusMessage",
    "encode",
    "parse_message",
]

#: The ``v`` field of every message; bump on any incompatible change.
PROTOCOL_VERSION = 1

ZoneState = Literal["outside", "wanting", "committed", "inside"]


class _Envelope(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    v: Literal[1] = 1
    sender: str = Field(alias="from", min_length=1)
    inc: int = Field(ge=0, description="incarnation of the sender (start time in ns)")
    msg_id: str = Field(min_length=1)
    ts: int = Field(ge=0, description="Lamport clock of the sender when it sent this")


class RequestMessage(_Envelope):
    """Ask every member of ``zone`` for a grant; retransmitted until the zone is committed."""

    type: Literal["request"] = "request"
    zone: int = Field(ge=0)
    req: int = Field(ge=0, description="request number within the incarnation")
    req_ts: int = Field(ge=0, description="Lamport time of the request (its priority)")


class GrantMessage(_Envelope):
    """Permission for request ``(to, to_inc, req)`` to enter ``zone``, valid ``lease_s``."""

    type: Literal["grant"] = "grant"
    zone: int = Field(ge=0)
    to: str = Field(min_length=1)
    to_inc: int = Field(ge=0)
    req: int = Field(ge=0)
    lease_s: float = Field(gt=0)
    at: float | None = Field(default=None, ge=0, allow_inf_nan=False,
                             description="scenario time (s) from which the grant holds")


class ReleaseMessage(_Envelope):
    """The sender has left ``zone`` (informative: deferred grants travel as grants)."""

    type: Literal["release"] = "release"
    zone: int = Field(ge=0)


class StatusMessage(_Envelope):
    """Heartbeat: the sender's state and number of commits for each of its zones."""

    type: Literal["status"] = "status"
    seq: int = Field(ge=0)
    zones: dict[int, ZoneState]
    entries: dict[int, int] = Field(default_factory=dict)
    s: float


class PoseMessage(_Envelope):
    """A batch of pose samples for the monitor (agents never use other robots' poses).

    ``t`` (simulated s), ``x``, ``y`` (m), ``theta`` (rad), ``s`` (unwrapped reference arc
    length, m) and ``err`` (tracking error, m) are parallel lists. ``state`` is the stage of
    the robot's next zone (``free``, ``ahead``, ``wanting``, ``committed``, ``inside``),
    ``zone`` its id, ``waiting_for`` the members whose grant is still missing.
    """

    type: Literal["pose"] = "pose"
    t: list[float]
    x: list[float]
    y: list[float]
    theta: list[float]
    s: list[float]
    err: list[float]
    state: str = ""
    zone: int | None = None
    laps: int = 0
    waiting_for: list[str] = Field(default_factory=list)


class ClearMessage(_Envelope):
    """Operator command: robot ``robot`` (dead) no longer blocks ``zone``."""

    type: Literal["clear"] = "clear"
    zone: int = Field(ge=0)
    robot: str = Field(min_length=1)


class StartMessage(_Envelope):
    """Runner command: simulated time 0 is wall time ``epoch`` (Unix s)."""

    type: Literal["start"] = "start"
    epoch: float


Message = Annotated[
    RequestMessage | GrantMessage | ReleaseMessage | StatusMessage | PoseMessage | ClearMessage
    | StartMessage,
    Field(discriminator="type"),
]
_ADAPTER: TypeAdapter[Any] = TypeAdapter(Message)


def encode(message: BaseModel) -> bytes:
    """JSON bytes of ``message`` with the ``from`` alias.

    Examples
    --------
    >>> m = ReleaseMessage(sender="a", inc=1, msg_id="a:1:7", ts=3, zone=0)
    >>> parse_message(encode(m)) == m
    True
    """
    return message.model_dump_json(by_alias=True).encode()


def parse_message(payload: bytes | str) -> Any:
    """The validated message in ``payload``, or ``None`` if it is not a valid v1 message.

    Examples
    --------
    >>> parse_message(b'{"v": 2, "type": "release"}') is None
    True
    >>> parse_message(b"not json") is None
    True
    """
    try:
        doc = json.loads(payload)
        return _ADAPTER.validate_python(doc)
    except (ValueError, ValidationError, TypeError):
        return None
