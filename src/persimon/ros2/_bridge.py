"""The agent's ROS 2 side: cmd_vel and reference out, odometry in, over rmw_zenoh keys."""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

from persimon.errors import InputError
from persimon.ros2._messages import (
    ODOMETRY,
    POSE_STAMPED,
    TWIST,
    Odometry,
    decode_odometry,
    encode_pose_stamped,
    encode_twist,
)
from persimon.ros2._wire import (
    attachment,
    entity_gid,
    liveliness_token,
    qualified_topic,
    topic_key,
)

__all__ = ["Ros2Bridge", "Ros2Settings"]

log = logging.getLogger("persimon.ros2")


@dataclass(frozen=True)
class Ros2Settings:
    """Where the bridge appears in the ROS 2 graph.

    Attributes
    ----------
    domain : int
        ROS domain id (``ROS_DOMAIN_ID``), >= 0.
    namespace : str
        Node namespace, ``/`` or ``/r1``; topics are ``<ns>/cmd_vel``, ``<ns>/odom`` and
        ``<ns>/persimon/reference``.
    node : str
        Node name.
    odom_timeout : float
        Wall seconds without odometry after which the agent falls back to its model.
    rate_hz : float
        Largest publishing rate of cmd_vel and the reference (wall Hz).
    frame_id : str
        Frame of the reference pose.
    """

    domain: int = 0
    namespace: str = "/"
    node: str = "persimon"
    odom_timeout: float = 0.5
    rate_hz: float = 50.0
    frame_id: str = "map"

    def __post_init__(self) -> None:
        if isinstance(self.domain, bool) or not isinstance(self.domain, int) or self.domain < 0:
            msg = f"--ros-domain must be an integer >= 0 (got {self.domain!r})"
            raise InputError(msg)
        ns = self.namespace
        if not ns.startswith("/") or "//" in ns or any(c in ns for c in " *$#?"):
            msg = f"--ros-namespace must be an absolute ROS namespace such as /r1 (got {ns!r})"
            raise InputError(msg)
        if not (self.odom_timeout > 0 and self.rate_hz > 0):
            msg = "odom_timeout and rate_hz must be > 0"
            raise InputError(msg)


class Ros2Bridge:
    """Publishes Twist on ``<ns>/cmd_vel`` and PoseStamped on ``<ns>/persimon/reference``,
    subscribes Odometry on ``<ns>/odom``, and declares the node, its two publishers and its
    subscriber with liveliness tokens, all on an open Zenoh session.

    Use :meth:`open` with the session, then :meth:`on_step` from the agent's control loop
    (it is the agent's ``io`` hook), then :meth:`close`.
    """

    def __init__(self, settings: Ros2Settings) -> None:
        try:
            import rosbags  # noqa: F401
            import xxhash  # noqa: F401
        except ImportError as e:
            msg = (f"--ros2 needs the ros2 extra (rosbags, xxhash): pip install "
                   f"'persimon[ros2]' ({e})")
            raise InputError(msg) from e
        self.settings = settings
        ns = settings.namespace
        self.topics = {"cmd_vel": qualified_topic(ns, "cmd_vel"),
                       "reference": qualified_topic(ns, "persimon/reference"),
                       "odom": qualified_topic(ns, "odom")}
        self.session: Any = None
        self._tokens: list[Any] = []
        self._pubs: dict[str, tuple[Any, bytes]] = {}
        self._sub: Any = None
        self._seq = 0
        self._lock = threading.Lock()
        self._odom: Odometry | None = None
        self._odom_wall = -float("inf")
        self._odom_count = 0
        self._adopted = 0
        self._using_odom = False
        self._last_pub = -float("inf")
        self.sent = {"cmd_vel": 0, "reference": 0}
        self.received = 0
        self.token_keys: list[str] = []

    # ------------------------------------------------------------------ lifecycle
    def open(self, session: Any) -> None:
        """Declare tokens, publishers and the odometry subscriber on ``session``."""
        import zenoh

        s = self.settings
        self.session = session
        zid = str(session.info.zid())
        node_id = 0
        token = liveliness_token(s.domain, zid, node_id, node_id, "NN",
                                 namespace=s.namespace, node=s.node)
        keys = [token]
        for eid, (name, typename, kind) in enumerate(
                (("cmd_vel", TWIST, "MP"), ("reference", POSE_STAMPED, "MP"),
                 ("odom", ODOMETRY, "MS")), start=1):
            tok = liveliness_token(s.domain, zid, node_id, eid, kind,  # type: ignore[arg-type]
                                   namespace=s.namespace, node=s.node,
                                   topic=self.topics[name], typename=typename)
            keys.append(tok)
            key = topic_key(s.domain, self.topics[name], typename)
            if kind == "MP":
                self._pubs[name] = (session.declare_publisher(
                    key, congestion_control=zenoh.CongestionControl.DROP), entity_gid(tok))
            else:
                self._sub = session.declare_subscriber(key, self._on_odom)
        self._tokens = [session.liveliness().declare_token(k) for k in keys]
        self.token_keys = keys

    def close(self) -> None:
        """Undeclare everything (the tokens vanish from ``ros2 topic list``)."""
        for t in self._tokens:
            t.undeclare()
        for p, _ in self._pubs.values():
            p.undeclare()
        if self._sub is not None:
            self._sub.undeclare()
        self._tokens, self._pubs, self._sub = [], {}, None

    # ------------------------------------------------------------------ traffic
    def _on_odom(self, sample: Any) -> None:
        try:
            od = decode_odometry(sample.payload.to_bytes())
        except Exception as e:  # a malformed sample must not kill the Zenoh thread
            log.warning("ignoring an odometry sample that does not decode: %s", e)
            return
        with self._lock:
            self._odom = od
            self._odom_wall = time.monotonic()
            self._odom_count += 1
            self.received += 1

    def _put(self, name: str, payload: bytes) -> None:
        pub, gid = self._pubs[name]
        self._seq += 1
        pub.put(payload, attachment=attachment(self._seq, time.time_ns(), gid))
        self.sent[name] += 1

    def odometry(self) -> Odometry | None:
        """The latest odometry if it is fresher than the timeout, else None (the switch
        between odometry and model is logged once each way)."""
        with self._lock:
            od, age = self._odom, time.monotonic() - self._odom_wall
        return self._check(od, age)

    def new_odometry(self) -> Odometry | None:
        """Like :meth:`odometry`, but only once per received message."""
        with self._lock:
            od, age, n = self._odom, time.monotonic() - self._odom_wall, self._odom_count
        od = self._check(od, age)
        if od is None or n == self._adopted:
            return None
        self._adopted = n
        return od

    def _check(self, od: Odometry | None, age: float) -> Odometry | None:
        fresh = od is not None and age <= self.settings.odom_timeout
        if fresh != self._using_odom and (fresh or self._odom is not None):
            if fresh:
                log.info("%s: odometry arrived; tracking the robot's pose",
                         self.topics["odom"])
            else:
                log.warning("%s: no odometry for %.2f s (timeout %.2f s); falling back to "
                            "the model", self.topics["odom"], age, self.settings.odom_timeout)
        self._using_odom = fresh
        return od if fresh else None

    def on_step(self, agent: Any, ref: Any, dt: float) -> None:
        """The agent's hook, called before its tracker steps: adopt a new odometry message as
        the tracker's state (between messages the unicycle model dead-reckons from it; after
        the timeout it runs alone), then publish the command the tracker applies, at most
        ``rate_hz`` times a second."""
        tr = agent.tracker
        od = self.new_odometry()
        if od is not None:
            tr.x, tr.y, tr.theta, tr.xi = od.x, od.y, od.theta, max(od.speed, 0.0)
        acc, omega = tr.control(ref)
        v = 0.0 if tr.holding else min(max(tr.xi + dt * acc, 0.0), tr.gains.v_max)
        if tr.holding:
            omega = 0.0
        now = time.monotonic()
        if self.session is None or now - self._last_pub < 1.0 / self.settings.rate_hz:
            return
        self._last_pub = now
        self._put("cmd_vel", encode_twist(v, omega))
        self._put("reference", encode_pose_stamped(
            agent.t, ref.px, ref.py, math.atan2(ref.vy, ref.vx) if ref.speed > 0 else tr.theta,
            self.settings.frame_id))
