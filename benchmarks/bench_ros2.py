"""Benchmark: ROS 2 message rates of `persimon agent --ros2` over loopback.

Run:  .venv/bin/python benchmarks/bench_ros2.py [--duration 5] [--odom-hz 50]

Starts a real `persimon agent ... --ros2` process (robot r1 of examples/minimal.yaml,
solved first) listening on a loopback port; a plain Zenoh peer subscribes to its cmd_vel
and reference keys (rmw_zenoh format) and publishes Odometry at --odom-hz. Printed: the
rates received (messages per wall second) next to the bridge's cap (50 Hz) and the
odometry rate sent, and the share of cmd_vel payloads that decode with rosbags.
"""

from __future__ import annotations

import argparse
import math
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    import zenoh

    from persimon.ros2 import topic_key
    from persimon.ros2._wire import typestore
    from persimon.runtime._transport import zenoh_config

    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--odom-hz", type=float, default=50.0)
    args = ap.parse_args()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ep = f"tcp/127.0.0.1:{port}"
    with tempfile.TemporaryDirectory() as d:
        sol = Path(d) / "sol.json"
        subprocess.run([sys.executable, "-m", "persimon", "solve", str(ROOT / "examples" /
                        "minimal.yaml"), "-o", str(sol)], check=True, capture_output=True)
        agent = subprocess.Popen([sys.executable, "-m", "persimon", "agent",
                                  str(ROOT / "examples" / "minimal.yaml"), "--solution",
                                  str(sol), "--robot", "r1", "--duration",
                                  str(args.duration + 3.0), "--listen", ep, "--ros2"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        peer = zenoh.open(zenoh_config([], [ep]))
        counts = {"cmd_vel": 0, "reference": 0, "decoded": 0}
        ts = typestore()

        def on_twist(sample: zenoh.Sample) -> None:
            counts["cmd_vel"] += 1
            ts.deserialize_cdr(sample.payload.to_bytes(), "geometry_msgs/msg/Twist")
            counts["decoded"] += 1

        subs = [peer.declare_subscriber(topic_key(0, "/r1/cmd_vel", "geometry_msgs/msg/Twist"),
                                        on_twist),
                peer.declare_subscriber(
                    topic_key(0, "/r1/persimon/reference", "geometry_msgs/msg/PoseStamped"),
                    lambda _s: counts.__setitem__("reference", counts["reference"] + 1))]
        pub = peer.declare_publisher(topic_key(0, "/r1/odom", "nav_msgs/msg/Odometry"))
        T = ts.types
        odom = bytes(ts.serialize_cdr(T["nav_msgs/msg/Odometry"](
            header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                sec=0, nanosec=0), frame_id="odom"), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=-1.0, y=-0.5, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
                covariance=__import__("numpy").zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](
                    linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                    angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                covariance=__import__("numpy").zeros(36))), "nav_msgs/msg/Odometry"))
        # Wait for the first command (agent start-up), then count over --duration.
        deadline = time.monotonic() + 60
        while counts["cmd_vel"] == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        start = dict(counts)
        t0 = time.monotonic()
        sent = 0
        while (now := time.monotonic()) < t0 + args.duration:
            pub.put(odom)
            sent += 1
            time.sleep(max(0.0, t0 + sent / args.odom_hz - now))
        span = time.monotonic() - t0
        got = {k: counts[k] - start[k] for k in counts}
        for s_ in subs:
            s_.undeclare()
        peer.close()
        agent.wait(timeout=60)
    print(f"cmd_vel   : {got['cmd_vel'] / span:6.1f} Hz received (cap 50 Hz), "
          f"{got['decoded']}/{got['cmd_vel']} decode with rosbags")
    print(f"reference : {got['reference'] / span:6.1f} Hz received (cap 50 Hz)")
    print(f"odometry  : {sent / span:6.1f} Hz sent to the agent over {span:.1f} s")
    assert math.isfinite(span)


if __name__ == "__main__":
    main()
