"""A pure-Python ROS 2 bridge over rmw_zenoh's wire format (extra ``persimon[ros2]``).

:class:`Ros2Bridge` lets ``persimon agent --ros2`` drive a ROS 2 robot: Twist commands out,
the reference pose out, Odometry in, all as rmw_zenoh key expressions, CDR payloads and
attachments, with liveliness tokens so the ROS 2 graph sees the node. The wire rules and
their sources: ``docs/ros2.md``.
"""

from persimon.ros2._bridge import Ros2Bridge, Ros2Settings
from persimon.ros2._messages import Odometry, decode_odometry, encode_pose_stamped, encode_twist
from persimon.ros2._wire import (
    attachment,
    dds_type_name,
    entity_gid,
    liveliness_token,
    parse_attachment,
    qualified_topic,
    topic_key,
    type_hash,
)

__all__ = [
    "Odometry",
    "Ros2Bridge",
    "Ros2Settings",
    "attachment",
    "dds_type_name",
    "decode_odometry",
    "encode_pose_stamped",
    "encode_twist",
    "entity_gid",
    "liveliness_token",
    "parse_attachment",
    "qualified_topic",
    "topic_key",
    "type_hash",
]
