"""The three ROS 2 messages of the bridge, as CDR bytes through rosbags."""

from __future__ import annotations

import math
from typing import NamedTuple

from persimon.ros2._wire import typestore

__all__ = ["ODOMETRY", "POSE_STAMPED", "TWIST", "Odometry", "decode_odometry",
           "encode_pose_stamped", "encode_twist"]

TWIST = "geometry_msgs/msg/Twist"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
ODOMETRY = "nav_msgs/msg/Odometry"


class Odometry(NamedTuple):
    """What the bridge uses of ``nav_msgs/msg/Odometry``: stamp (s), planar pose (m, rad)
    and forward speed (m/s, ``twist.twist.linear.x`` in the body frame)."""

    stamp: float
    x: float
    y: float
    theta: float
    speed: float


def _stamp(t: float) -> object:
    ts = typestore()
    sec = math.floor(t)
    return ts.types["builtin_interfaces/msg/Time"](
        sec=int(sec), nanosec=min(round((t - sec) * 1e9), 999_999_999))


def encode_twist(v: float, omega: float) -> bytes:
    """CDR of a Twist with ``linear.x = v`` (m/s) and ``angular.z = omega`` (rad/s)."""
    ts = typestore()
    V = ts.types["geometry_msgs/msg/Vector3"]
    msg = ts.types[TWIST](linear=V(x=float(v), y=0.0, z=0.0),
                          angular=V(x=0.0, y=0.0, z=float(omega)))
    return bytes(ts.serialize_cdr(msg, TWIST))


def encode_pose_stamped(t: float, x: float, y: float, theta: float,
                        frame_id: str = "map") -> bytes:
    """CDR of a PoseStamped at time ``t`` (s): position (x, y, 0), yaw ``theta`` (rad)."""
    ts = typestore()
    T = ts.types
    header = T["std_msgs/msg/Header"](stamp=_stamp(t), frame_id=frame_id)
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2)))
    return bytes(ts.serialize_cdr(T[POSE_STAMPED](header=header, pose=pose), POSE_STAMPED))


def decode_odometry(data: bytes) -> Odometry:
    """The planar pose and forward speed of an Odometry message (CDR bytes)."""
    msg = typestore().deserialize_cdr(bytes(data), ODOMETRY)
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    stamp = float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)
    return Odometry(stamp, float(p.x), float(p.y), yaw, float(msg.twist.twist.linear.x))
