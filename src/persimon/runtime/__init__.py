"""Distributed runtime: one process per robot over Zenoh, zone protocol, unicycle tracking.

See ``docs/runtime.md`` for the messages, the key expressions, the protocol and its safety
and liveness argument.
"""

from persimon.runtime._agent import Agent, AgentConfig, ZoneLeg
from persimon.runtime._drift import PhaseDrift, phase_drift, synchronised_plans
from persimon.runtime._field import FieldIntegrator, Track
from persimon.runtime._messages import (
    PROTOCOL_VERSION,
    ClearMessage,
    GrantMessage,
    PoseMessage,
    ReleaseMessage,
    RequestMessage,
    StartMessage,
    StatusMessage,
    encode,
    parse_message,
)
from persimon.runtime._monitor import LOG_FORMAT, Monitor, clearance_matrix, read_log
from persimon.runtime._operator import clear_zone
from persimon.runtime._protocol import PeerView, ZoneProtocol
from persimon.runtime._quadrotor import PointMassTracker
from persimon.runtime._reference import ReferenceMotion, planned_trajectory
from persimon.runtime._replay import replay_log
from persimon.runtime._runner import Runner, RunResult, run
from persimon.runtime._setup import (
    DEFAULT_BASE_PORT,
    DEFAULT_TRACKING_MARGIN,
    check_starts,
    default_endpoints,
    free_base_port,
    make_agent,
    robot_motion,
    runtime_zones,
)
from persimon.runtime._tracking import (
    DFLTracker,
    PathSampler,
    Pose,
    Reference,
    TrackerGains,
)
from persimon.runtime._transport import Faults, LivelinessEvent, Transport

# Plain sorted() order, as tests/test_exported_members.py checks (not ruff's isort order).
__all__ = [  # noqa: RUF022
    "Agent",
    "AgentConfig",
    "ClearMessage",
    "DEFAULT_BASE_PORT",
    "DEFAULT_TRACKING_MARGIN",
    "DFLTracker",
    "Faults",
    "FieldIntegrator",
    "GrantMessage",
    "LOG_FORMAT",
    "LivelinessEvent",
    "Monitor",
    "PROTOCOL_VERSION",
    "PathSampler",
    "PeerView",
    "PhaseDrift",
    "PointMassTracker",
    "Pose",
    "PoseMessage",
    "Reference",
    "ReferenceMotion",
    "ReleaseMessage",
    "RequestMessage",
    "RunResult",
    "Runner",
    "StartMessage",
    "StatusMessage",
    "Track",
    "TrackerGains",
    "Transport",
    "ZoneLeg",
    "ZoneProtocol",
    "check_starts",
    "clear_zone",
    "clearance_matrix",
    "default_endpoints",
    "encode",
    "free_base_port",
    "make_agent",
    "parse_message",
    "phase_drift",
    "planned_trajectory",
    "read_log",
    "replay_log",
    "robot_motion",
    "run",
    "runtime_zones",
    "synchronised_plans",
]
