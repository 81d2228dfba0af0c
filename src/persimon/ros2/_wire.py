"""The rmw_zenoh wire format: key expressions, liveliness tokens, attachments, CDR.

Everything here is a pure function of its arguments, checked byte for byte in the tests
against literals taken from rmw_zenoh and against rosbags' own serialiser; the sources of
each rule are listed in ``docs/ros2.md``.
"""

from __future__ import annotations

import functools
import struct
from typing import Any, Literal

from persimon.errors import InputError

__all__ = [
    "ENTITY_KINDS",
    "QOS_RELIABLE_VOLATILE",
    "attachment",
    "dds_type_name",
    "entity_gid",
    "liveliness_token",
    "mangle",
    "parse_attachment",
    "qualified_topic",
    "topic_key",
    "type_hash",
    "typestore",
]

#: Entity kinds of a liveliness token: node, publisher, subscriber, service, client.
ENTITY_KINDS = ("NN", "MP", "MS", "SS", "SC")
EntityKind = Literal["NN", "MP", "MS", "SS", "SC"]

#: QoS field of a token for RELIABLE, VOLATILE, KEEP_LAST depth 10, other policies default.
#: rmw_zenoh writes only what differs from its own default (reliable, transient local,
#: keep last 42, infinite deadline/lifespan/lease, automatic liveliness), each policy number
#: as its rmw enum value:
#: ``<rel>:<dur>:<hist>,<depth>:<dl s>,<dl ns>:<ls s>,<ls ns>:<lv>,<lease s>,<lease ns>``.
QOS_RELIABLE_VOLATILE = ":2:,10:,:,:,,"


@functools.cache
def typestore() -> Any:
    """rosbags' type store of the newest ROS 2 distribution it knows (message classes,
    CDR serialiser, RIHS01 hashes)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.LATEST)


def dds_type_name(typename: str) -> str:
    """``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_`` (the DDS name rmw_zenoh puts in keys).

    >>> dds_type_name("geometry_msgs/msg/Twist")
    'geometry_msgs::msg::dds_::Twist_'
    """
    parts = typename.split("/")
    if len(parts) != 3 or not all(parts):
        msg = f"a ROS 2 type name is package/msg/Name (got {typename!r})"
        raise InputError(msg)
    pkg, kind, name = parts
    return f"{pkg}::{kind}::dds_::{name}_"


@functools.cache
def type_hash(typename: str) -> str:
    """The RIHS01 type hash of ``typename`` (``RIHS01_<64 hex>``), from rosbags."""
    return str(typestore().hash_rihs01(typename))


def qualified_topic(namespace: str, topic: str) -> str:
    """The fully qualified topic ``/<ns>/<topic>`` (``namespace`` ``/`` or ``/r1``).

    >>> qualified_topic("/r1", "cmd_vel"), qualified_topic("/", "odom")
    ('/r1/cmd_vel', '/odom')
    """
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{topic.strip('/')}"


def topic_key(domain: int, topic: str, typename: str) -> str:
    """Data key ``<domain>/<topic without leading/trailing '/'>/<DDS type>/<RIHS01 hash>``.

    >>> topic_key(0, "/chatter", "std_msgs/msg/String")[:45]
    '0/chatter/std_msgs::msg::dds_::String_/RIHS01'
    """
    return f"{int(domain)}/{topic.strip('/')}/{dds_type_name(typename)}/{type_hash(typename)}"


def mangle(name: str) -> str:
    """A name inside a liveliness token: every ``/`` becomes ``%`` (so ``/`` is ``%``)."""
    return name.replace("/", "%")


def liveliness_token(
    domain: int, zid: str, node_id: int, entity_id: int, kind: EntityKind, *,
    namespace: str, node: str, enclave: str = "/", topic: str | None = None,
    typename: str | None = None, qos: str = QOS_RELIABLE_VOLATILE,
) -> str:
    """``@ros2_lv/<domain>/<zid>/<nid>/<id>/<kind>/<enclave>/<ns>/<node>`` and, for
    publishers and subscribers, ``/<topic>/<DDS type>/<hash>/<qos>`` (names mangled).

    A node's token has ``entity_id == node_id``.
    """
    if kind not in ENTITY_KINDS:
        msg = f"entity kind must be one of {', '.join(ENTITY_KINDS)} (got {kind!r})"
        raise InputError(msg)
    parts = ["@ros2_lv", str(int(domain)), zid, str(int(node_id)), str(int(entity_id)), kind,
             mangle(enclave), mangle(namespace), mangle(node)]
    if kind != "NN":
        if topic is None or typename is None:
            msg = f"a {kind} token needs a topic and a type"
            raise InputError(msg)
        parts += [mangle(topic), dds_type_name(typename), type_hash(typename), qos]
    return "/".join(parts)


def entity_gid(token: str) -> bytes:
    """The 16-byte GID rmw_zenoh derives from an entity's liveliness key expression: XXH3
    128-bit hash, low 64 bits then high 64 bits, each little-endian."""
    import xxhash

    h = int(xxhash.xxh3_128_intdigest(token.encode()))
    return (h & ((1 << 64) - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")


def attachment(sequence: int, timestamp_ns: int, gid: bytes) -> bytes:
    """The attachment of every sample: i64 sequence number and i64 source timestamp (ns),
    little-endian, then the GID as a length-prefixed byte sequence (one LEB128 byte, 16):
    33 bytes, the Zenoh serialisation of ``(i64, i64, [u8; 16])``."""
    if len(gid) != 16:
        msg = f"a GID has 16 bytes (got {len(gid)})"
        raise InputError(msg)
    return struct.pack("<qqB", int(sequence), int(timestamp_ns), 16) + bytes(gid)


def parse_attachment(data: bytes) -> tuple[int, int, bytes]:
    """``(sequence, timestamp_ns, gid)`` of an attachment written by :func:`attachment`."""
    if len(data) != 33 or data[16] != 16:
        msg = f"an rmw_zenoh attachment has 33 bytes ending in a 16-byte GID (got {len(data)})"
        raise InputError(msg)
    seq, ts = struct.unpack_from("<qq", data)
    return int(seq), int(ts), bytes(data[17:])
