"""rmw_zenoh wire format, byte for byte, against literals and independent serialisers."""

from __future__ import annotations

import math
import struct

import pytest

pytest.importorskip("rosbags")

from persimon.errors import InputError
from persimon.ros2 import (
    attachment,
    dds_type_name,
    decode_odometry,
    encode_pose_stamped,
    encode_twist,
    entity_gid,
    liveliness_token,
    parse_attachment,
    qualified_topic,
    topic_key,
    type_hash,
)
from persimon.ros2._wire import typestore

# Hashes as they appear in rmw_zenoh key expressions published by ROS 2 installations
# (rmw_zenoh's design document and several independent projects' constants).
STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
TWIST_HASH = "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"


def test_keys_and_hashes_match_rmw_zenoh_literals() -> None:
    assert type_hash("std_msgs/msg/String") == STRING_HASH
    assert type_hash("geometry_msgs/msg/Twist") == TWIST_HASH
    assert topic_key(0, "/chatter", "std_msgs/msg/String") == (
        "0/chatter/std_msgs::msg::dds_::String_/" + STRING_HASH)
    assert topic_key(3, "/mobile_base/commands/velocity/", "geometry_msgs/msg/Twist") == (
        "3/mobile_base/commands/velocity/geometry_msgs::msg::dds_::Twist_/" + TWIST_HASH)
    assert topic_key(0, qualified_topic("/r1", "cmd_vel"), "geometry_msgs/msg/Twist") == (
        "0/r1/cmd_vel/geometry_msgs::msg::dds_::Twist_/" + TWIST_HASH)
    assert dds_type_name("nav_msgs/msg/Odometry") == "nav_msgs::msg::dds_::Odometry_"
    with pytest.raises(InputError, match="package/msg/Name"):
        dds_type_name("Twist")


def test_liveliness_tokens_follow_the_keyexpr_index_layout() -> None:
    # A subscriber token published by an rmw_zenoh node /nucleo_h743zi2 (namespace /,
    # enclave /) on /nucleo/cmd_vel with default QoS, as found in a public project:
    expected = ("@ros2_lv/0/100f0e0d0c0b0a090807060504030201/0/16/MS/%/%/nucleo_h743zi2/"
                "%nucleo%cmd_vel/geometry_msgs::msg::dds_::Twist_/" + TWIST_HASH + "/::,:,:,:,,")
    got = liveliness_token(0, "100f0e0d0c0b0a090807060504030201", 0, 16, "MS", namespace="/",
                           node="nucleo_h743zi2", topic="/nucleo/cmd_vel",
                           typename="geometry_msgs/msg/Twist", qos="::,:,:,:,,")
    assert got == expected
    node = liveliness_token(2, "abc", 7, 7, "NN", namespace="/r1/sub", node="n")
    assert node == "@ros2_lv/2/abc/7/7/NN/%/%r1%sub/n"
    with pytest.raises(InputError, match="needs a topic and a type"):
        liveliness_token(0, "abc", 0, 1, "MP", namespace="/", node="n")


def test_gid_is_the_xxh3_128_of_the_token_low_half_first() -> None:
    # XXH3-128 of the empty input is 99aa06d3014798d86001c324468d497f (canonical, big
    # endian: high 64 bits first); rmw_zenoh copies low64 then high64 in host order.
    assert entity_gid("") == bytes.fromhex("7f498d4624c30160d8984701d306aa99")


def test_attachment_is_33_bytes_and_matches_zenoh_serialisation() -> None:
    import zenoh.ext as ze

    gid = bytes(range(16))
    ours = attachment(5, 1_700_000_000_123_456_789, gid)
    # Independent serialiser: Zenoh's own, of (i64, i64, bytes) (a bytes value is written
    # with its LEB128 length, here one byte 0x10).
    theirs = ze.z_serialize((ze.Int64(5), ze.Int64(1_700_000_000_123_456_789), gid))
    assert ours == theirs.to_bytes()
    assert len(ours) == 33
    assert parse_attachment(ours) == (5, 1_700_000_000_123_456_789, gid)


def test_twist_payload_byte_for_byte() -> None:
    # CDR little endian: encapsulation 00 01 00 00, then six float64 (aligned to 8 from the
    # start of the data): linear (1.5, 0, 0), angular (0, 0, -0.25).
    data = encode_twist(1.5, -0.25)
    assert data == b"\x00\x01\x00\x00" + struct.pack("<6d", 1.5, 0, 0, 0, 0, -0.25)
    ts = typestore()
    msg = ts.deserialize_cdr(data, "geometry_msgs/msg/Twist")
    assert (msg.linear.x, msg.angular.z) == (1.5, -0.25)


def test_pose_stamped_payload_byte_for_byte() -> None:
    # Header: stamp (int32 sec, uint32 nanosec), frame_id "map" as uint32 length 4 + "map\0":
    # 16 bytes, so the float64s that follow are already 8-aligned (alignment counts from the
    # end of the encapsulation header): position (3 float64), orientation (4 float64), yaw
    # π/2 -> (0, 0, sin π/4, cos π/4).
    data = encode_pose_stamped(12.25, 1.0, -2.0, math.pi / 2)
    s = math.sin(math.pi / 4)
    body = (struct.pack("<iI", 12, 250_000_000) + struct.pack("<I", 4) + b"map\x00"
            + struct.pack("<7d", 1.0, -2.0, 0.0, 0.0, 0.0, s, math.cos(math.pi / 4)))
    assert data == b"\x00\x01\x00\x00" + body


def test_odometry_decodes_pose_yaw_and_speed() -> None:
    ts = typestore()
    T = ts.types
    yaw = -2.5
    msg = T["nav_msgs/msg/Odometry"](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=3, nanosec=500_000_000),
            frame_id="odom"),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=0.5, y=1.5, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](
                    x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))),
            covariance=__import__("numpy").zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](
                linear=T["geometry_msgs/msg/Vector3"](x=0.8, y=0.0, z=0.0),
                angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.1)),
            covariance=__import__("numpy").zeros(36)))
    od = decode_odometry(bytes(ts.serialize_cdr(msg, "nav_msgs/msg/Odometry")))
    assert od.stamp == 3.5
    assert (od.x, od.y, od.speed) == (0.5, 1.5, 0.8)
    assert od.theta == pytest.approx(yaw, abs=1e-12)


def test_agent_cli_refuses_a_relative_namespace(tmp_path: object) -> None:
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    d = Path(str(tmp_path))
    sol = d / "sol.json"
    subprocess.run([sys.executable, "-m", "persimon", "solve", str(root / "examples" /
                    "minimal.yaml"), "-o", str(sol)], check=True, capture_output=True)
    res = subprocess.run([sys.executable, "-m", "persimon", "agent", str(root / "examples" /
                          "minimal.yaml"), "--solution", str(sol), "--robot", "r1", "--ros2",
                          "--ros-namespace", "r1", "--duration", "1"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "persimon: error: --ros-namespace must be an absolute ROS namespace such as /r1 "
        "(got 'r1')"]
