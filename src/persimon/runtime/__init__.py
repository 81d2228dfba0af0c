"""Distributed runtime: one process per robot over Zenoh, zone protocol, unicycle tracking.

See ``docs/runtime.md`` for the messages, the key expressions, the protocol and its safety
and liveness argument.
"""

from persimon.runtime._agent import Agent, AgentConfig, ZoneLeg
from persimon.runtime._messages import (
    PROTOCOL_VERSION,
    ClearMessage,
    GrantMessage,
    PoseMessage,
    ReleaseMessage,
    RequestMessage,
    StatusMessage,
    encode,
    parse_message,
)
from persimon.runtime._protocol import PeerView, ZoneProtocol
from persimon.runtime._setup import (
    DEFAULT_BASE_PORT,
    DEFAULT_TRACKING_MARGIN,
    default_endpoints,
    free_base_port,
    make_agent,
    runtime_zones,
)
from persimon.runtime._tracking import (
    DFLTracker,
    PathSampler,
    Pose,
    Reference,
    ReferenceMotion,
    TrackerGains,
)
from persimon.runtime._transport import Faults, LivelinessEvent, Transport

__all__ = [
    "DEFAULT_BASE_PORT",
    "DEFAULT_TRACKING_MARGIN",
    "PROTOCOL_VERSION",
    "Agent",
    "AgentConfig",
    "ClearMessage",
    "DFLTracker",
    "Faults",
    "GrantMessage",
    "LivelinessEvent",
    "PathSampler",
    "PeerView",
    "Pose",
    "PoseMessage",
    "Reference",
    "ReferenceMotion",
    "ReleaseMessage",
    "RequestMessage",
    "StatusMessage",
    "TrackerGains",
    "Transport",
    "ZoneLeg",
    "ZoneProtocol",
    "default_endpoints",
    "encode",
    "free_base_port",
    "make_agent",
    "parse_message",
    "runtime_zones",
]
