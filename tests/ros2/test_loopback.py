"""The bridge on real Zenoh sessions over loopback: a plain Zenoh peer decodes our Twist
with rosbags, sees our liveliness tokens, and drives the agent with its own Odometry."""

from __future__ import annotations

import logging
import math
import os
import shutil
import socket
import subprocess
import threading
import time
from typing import Any

import pytest

pytest.importorskip("rosbags")

from persimon.geometry import ClosedPath
from persimon.motion import SpeedProfile
from persimon.ros2 import Ros2Bridge, Ros2Settings, entity_gid, parse_attachment
from persimon.ros2._wire import typestore
from persimon.runtime import Agent, AgentConfig
from persimon.runtime._transport import zenoh_config

pytestmark = pytest.mark.network

TWIST_HASH = "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _odometry(x: float, y: float, yaw: float) -> bytes:
    import numpy as np

    ts = typestore()
    T = ts.types
    msg = T["nav_msgs/msg/Odometry"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
                                        frame_id="odom"),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](
                    x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))),
            covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](
                linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36)))
    return bytes(ts.serialize_cdr(msg, "nav_msgs/msg/Odometry"))


def test_agent_publishes_twist_declares_tokens_and_follows_odometry(
        caplog: pytest.LogCaptureFixture) -> None:
    import zenoh

    port = _port()
    endpoint = f"tcp/127.0.0.1:{port}"
    # A robot on a circle of radius 1.5 m at 0.5 m/s, starting at (1.5, 0) heading +y.
    path = ClosedPath.circle([0.0, 0.0], 1.5, tolerance=0.002)
    cfg = AgentConfig(duration=5.0, listen=(endpoint,), session="ros2test")
    agent = Agent("r1", path, SpeedProfile.constant(path.length, 0.5), [], cfg, start=0.0)
    bridge = Ros2Bridge(Ros2Settings(namespace="/r1", node="persimon_r1", odom_timeout=0.3))
    agent.io = bridge
    seen: list[tuple[float, float, float, float, float, bool, int]] = []
    on_step = bridge.on_step

    def record(a: Any, ref: Any, dt: float) -> None:
        on_step(a, ref, dt)  # adopts a new odometry message before the tracker steps
        seen.append((a.t, a.tracker.x, a.tracker.y, ref.px, ref.py, bridge._using_odom,
                     bridge._adopted))

    bridge.on_step = record  # type: ignore[method-assign]

    peer = zenoh.open(zenoh_config([], [endpoint]))
    twists: list[tuple[bytes, bytes]] = []
    key = f"0/r1/cmd_vel/geometry_msgs::msg::dds_::Twist_/{TWIST_HASH}"
    sub = peer.declare_subscriber(key, lambda s: twists.append(
        (s.payload.to_bytes(), s.attachment.to_bytes())))
    odom_key = ("0/r1/odom/nav_msgs::msg::dds_::Odometry_/"
                + typestore().hash_rihs01("nav_msgs/msg/Odometry"))
    caplog.set_level(logging.INFO, logger="persimon.ros2")
    runner = threading.Thread(target=agent.run)
    runner.start()
    try:
        # The "real robot" stands still at P = (1.8, 0.0), 0.3 m outside the start, and
        # reports it at 50 Hz for 1 s (wall) once the agent is up, then its odometry stops.
        pub = peer.declare_publisher(odom_key)
        deadline = time.monotonic() + 30
        while not twists and time.monotonic() < deadline:  # the bridge is open and stepping
            time.sleep(0.01)
        tokens: list[str] = []
        while len(tokens) < 4 and time.monotonic() < deadline:
            tokens = [str(r.ok.key_expr) for r in peer.liveliness().get("@ros2_lv/0/**",
                                                                         timeout=2.0) if r.ok]
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            pub.put(_odometry(1.8, 0.0, math.pi / 2))
            time.sleep(0.02)
    finally:
        runner.join(timeout=20)
        sub.undeclare()
        peer.close()
    assert not runner.is_alive()
    # Tokens: the node, two publishers, one subscriber, with the ROS names mangled.
    zid = bridge.token_keys[0].split("/")[2]
    assert sorted(tokens) == sorted(bridge.token_keys)
    assert f"@ros2_lv/0/{zid}/0/0/NN/%/%r1/persimon_r1" in tokens
    assert any(t.startswith(f"@ros2_lv/0/{zid}/0/1/MP/%/%r1/persimon_r1/%r1%cmd_vel/"
                            "geometry_msgs::msg::dds_::Twist_/" + TWIST_HASH) for t in tokens)
    assert any("/MS/%/%r1/persimon_r1/%r1%odom/nav_msgs::msg::dds_::Odometry_/" in t
               for t in tokens)
    # Twists decode with rosbags; attachments count up and carry the publisher's GID.
    assert len(twists) > 20
    ts = typestore()
    for payload, _ in twists:
        m = ts.deserialize_cdr(payload, "geometry_msgs/msg/Twist")
        assert 0.0 <= m.linear.x <= agent.tracker.gains.v_max
        assert (m.linear.y, m.linear.z, m.angular.x, m.angular.y) == (0, 0, 0, 0)
    atts = [parse_attachment(a) for _, a in twists]
    seqs = [a[0] for a in atts]
    assert seqs == sorted(seqs)
    assert len(set(seqs)) == len(seqs)
    cmd_token = next(t for t in bridge.token_keys if "%cmd_vel/" in t)
    assert {a[2] for a in atts} == {entity_gid(cmd_token)}
    # While odometry streams, the tracker is put at P at every new message, and between two
    # messages the model moves it at most v_max x (time since the message) from there; so
    # its error is the distance from P to the reference, within that drift.
    with_odom = [s for s in seen if s[5]]
    assert len(with_odom) > 20
    v_max = agent.tracker.gains.v_max
    adopted_at = {}
    for k, row in enumerate(seen):
        if row[5] and (k == 0 or row[6] != seen[k - 1][6]):
            adopted_at[row[6]] = row[0]
            assert (row[1], row[2]) == (1.8, 0.0)
    assert len(adopted_at) > 10
    errs = []
    for t, x, y, px, py, _, n in with_odom:
        drift = v_max * (t - adopted_at[n]) + 1e-9
        assert math.hypot(x - 1.8, y) <= drift
        assert abs(math.hypot(px - x, py - y) - math.hypot(px - 1.8, py)) <= drift
        errs.append(math.hypot(px - x, py - y))
    # After the timeout the model runs alone and the tracker closes in on the reference.
    after = seen[seen.index(with_odom[-1]) + 1:]
    assert after
    assert not any(row[5] for row in after)
    last = after[-1]
    assert math.hypot(last[3] - last[1], last[4] - last[2]) < 0.5 * max(errs)
    msgs = [r.getMessage() for r in caplog.records]
    assert any("odometry arrived" in m for m in msgs)
    assert any("falling back to the model" in m for m in msgs)


@pytest.mark.skipif(shutil.which("ros2") is None,
                    reason="no ROS 2 installation here (`ros2` is not on PATH); this test "
                           "lists our topics with a real rmw_zenoh graph when one is")
def test_ros2_topic_list_sees_the_bridge() -> None:  # pragma: no cover - needs ROS 2
    import zenoh

    bridge = Ros2Bridge(Ros2Settings(namespace="/r1", node="persimon_r1"))
    session = zenoh.open(zenoh.Config())
    bridge.open(session)
    try:
        out = subprocess.run(["ros2", "topic", "list", "--no-daemon"], capture_output=True,
                             text=True, timeout=60,
                             env={**os.environ, "RMW_IMPLEMENTATION": "rmw_zenoh_cpp"})
        assert "/r1/cmd_vel" in out.stdout
        assert "/r1/odom" in out.stdout
    finally:
        bridge.close()
        session.close()


@pytest.mark.slow
def test_run_with_ros2_gives_every_agent_a_bridge(tmp_path: Any) -> None:
    # `persimon run --ros2`: each agent process (real subprocesses of the runner) publishes
    # its own /<robot>/cmd_vel; a peer on robot r1's loopback port receives r1's Twists.
    import zenoh

    from persimon.controllers import solve, write_solution
    from persimon.runtime import run
    from persimon.runtime._setup import free_base_port
    from persimon.scenario import load_scenario

    root = __import__("pathlib").Path(__file__).resolve().parents[2]
    scen = root / "examples" / "minimal.yaml"
    sol = tmp_path / "sol.json"
    write_solution(solve(load_scenario(scen)), sol)
    base = free_base_port(4)
    peer = zenoh.open(zenoh_config([], [f"tcp/127.0.0.1:{base}"]))
    got: list[bytes] = []
    sub = peer.declare_subscriber(
        f"0/r1/cmd_vel/geometry_msgs::msg::dds_::Twist_/{TWIST_HASH}",
        lambda s: got.append(s.payload.to_bytes()))
    try:
        res = run(scen, sol, 3.0, log=tmp_path / "run.jsonl", base_port=base,
                  agent_args=["--ros2"])
    finally:
        sub.undeclare()
        peer.close()
    assert set(res.exit_codes.values()) == {0}
    assert len(got) > 10
    ts = typestore()
    assert all(ts.deserialize_cdr(b, "geometry_msgs/msg/Twist").linear.x >= 0 for b in got)
