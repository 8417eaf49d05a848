"""rosbag2 recordings of the contract's topics, in the MCAP storage format (base layer).

``BagWriter`` writes one rosbag2 directory (``metadata.yaml`` + ``<name>.mcap``) with the
``rosbags`` library and the ROS 2 Jazzy type store; the recorder node and the headless runner
both use it, so their bags hold the same topics, types, QoS and stamps. Each message is logged
at its own sim stamp (its header stamp; /clock's value; an event's ``stamp``), never at wall
time, so a lockstep bag is the same however fast the graph ran.

``checkpoint()`` (called at every episode end) closes the pending chunk and flushes it to disk:
a recording killed with kill -9 keeps every finished chunk, readable without its summary
(``read_messages`` streams a file cut short up to its last whole record; ``ros2 bag reindex``
restores its metadata.yaml).
"""
from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Iterable, Iterator

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from arena_sim import codec
from arena_sim.errors import ArenaError

# The topics a recording holds by default: every topic of the contract but the markers
# (a view of /obstacles, not data).
RECORD_TOPICS = ("/clock", "/map", "/scan", "/odom", "/goal_pose", "/plan", "/subgoal", "/local_plan", "/cmd_vel",
                 "/obstacles", "/arena/events")
BAG_DIR = "bags"


class BagError(ArenaError):
    """A bag that cannot be written or read (one line)."""


def msgtype_name(topic: str) -> str:
    """'nav_msgs/msg/Odometry' for /odom: the type name rosbag2 stores."""
    cls = codec.TOPICS[topic].msg_type
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def parse_topics(text: str) -> tuple[str, ...]:
    """``--record-topics /odom,/scan``: the named topics of RECORD_TOPICS, in that order."""
    names = [t.strip() for t in text.split(",") if t.strip()]
    unknown = [t for t in names if t not in RECORD_TOPICS]
    if unknown or not names:
        raise BagError(f"--record-topics: {', '.join(unknown) if unknown else 'no topic given'} "
                       f"(topics that can be recorded: {', '.join(RECORD_TOPICS)})")
    return tuple(t for t in RECORD_TOPICS if t in names)


def stamp_of(topic: str, raw: bytes) -> int:
    """The sim stamp (ns) of a serialized message: every recorded type but String starts with a
    builtin_interfaces/Time (its header's, or /clock's own), right after the 4-byte CDR
    encapsulation header; an event carries its stamp in its JSON."""
    if topic == "/arena/events":
        (n,) = struct.unpack_from("<I", raw, 4)
        return int(json.loads(bytes(raw[8:8 + n - 1]).decode("utf-8"))["stamp"])
    sec, nsec = struct.unpack_from("<iI", raw, 4)
    return sec * 1_000_000_000 + nsec


def _qos(profile: QoSProfile):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    never = QosTime(sec=2147483647, nsec=4294967295)  # how rosbag2 writes "infinite"
    return Qos(history=QosHistory.KEEP_ALL if profile.history == HistoryPolicy.KEEP_ALL else QosHistory.KEEP_LAST,
               depth=profile.depth,
               reliability=(QosReliability.RELIABLE if profile.reliability == ReliabilityPolicy.RELIABLE
                            else QosReliability.BEST_EFFORT),
               durability=(QosDurability.TRANSIENT_LOCAL if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                           else QosDurability.VOLATILE),
               deadline=never, lifespan=never, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=never, avoid_ros_namespace_conventions=False)


def free_bag_path(parent: Path, name: str) -> Path:
    """``parent/name``, or ``name.1``, ``name.2`` ... when a resumed run finds earlier bags there."""
    path, k = parent / name, 0
    while path.exists():
        k += 1
        path = parent / f"{name}.{k}"
    return path


class BagWriter:
    """One rosbag2 directory in MCAP; ``write(topic, raw)`` takes the CDR bytes of a contract topic."""

    def __init__(self, path: Path, topics: Iterable[str] = RECORD_TOPICS):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
        self.path = Path(path)
        self.topics = tuple(topics)
        self.counts = {t: 0 for t in self.topics}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except Exception as e:  # rosbags' WriterError, or the OS
            raise BagError(f"{self.path}: cannot write a bag there ({e})") from None
        store = get_typestore(Stores.ROS2_JAZZY)
        self._conns = {t: self._writer.add_connection(t, msgtype_name(t), typestore=store,
                                                      offered_qos_profiles=[_qos(codec.qos_for(t))])
                       for t in self.topics}
        self.closed = False

    def write(self, topic: str, raw: bytes, stamp: int | None = None) -> None:
        if self.closed or topic not in self._conns:
            return
        self._writer.write(self._conns[topic], stamp_of(topic, raw) if stamp is None else stamp, bytes(raw))
        self.counts[topic] += 1

    def write_message(self, topic: str, msg) -> None:
        """A message object of the contract (the headless runner's path: serialized as rclpy would)."""
        if topic in self._conns and not self.closed:
            self.write(topic, serialize_message(msg))

    def checkpoint(self) -> None:
        """Close the pending chunk and flush it: what is written so far survives a kill -9."""
        storage = self._writer.storage
        if self.closed or storage is None:
            return
        if storage.chunk.bio.tell():
            storage.close_chunk()
        storage.bio.flush()

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._writer.close()


def bag_file(path: Path) -> Path:
    """The .mcap file of a bag directory (or the file itself)."""
    path = Path(path)
    if path.is_file():
        return path
    files = sorted(path.glob("*.mcap")) if path.is_dir() else []
    if not files:
        raise BagError(f"{path}: no rosbag2 MCAP bag there (a directory with a .mcap file, or the .mcap file)")
    return files[0]


def read_messages(path: Path, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
    """(topic, log stamp ns, CDR bytes) in file order; a file cut short ends at its last whole record."""
    from mcap.exceptions import InvalidMagic, McapError
    from mcap.reader import NonSeekingReader
    wanted = None if topics is None else set(topics)
    f = bag_file(path)
    with open(f, "rb") as stream:
        try:
            reader = NonSeekingReader(stream, validate_crcs=True)
            for _schema, channel, message in reader.iter_messages(log_time_order=False):
                if wanted is None or channel.topic in wanted:
                    yield channel.topic, message.log_time, message.data
        except InvalidMagic:
            raise BagError(f"{f}: not an MCAP file") from None
        except (McapError, EOFError, struct.error):
            return  # cut short (kill -9): everything before the broken record was read


def decode(topic: str, raw: bytes):
    """The rclpy message of a contract topic from its CDR bytes."""
    return deserialize_message(raw, codec.TOPICS[topic].msg_type)
