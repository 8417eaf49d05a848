"""The per-step messages as serialized CDR bytes, written and read without rclpy's message classes.

Why: rclpy turns a received message into one Python object per nested message, through the
generated constructors. A 32-pose nav_msgs/Path takes ~550 us to take that way and ~180 us to
build and publish, more than DWA's whole step; an Odometry ~40 us. The nodes on the lockstep
path publish these bytes (``Publisher.publish`` sends ``bytes`` as they are) and subscribe with
``raw=True``; the headless loop round-trips its plans and observations through the same bytes,
so both modes see exactly what the wire carries. Subscribers that take the message types (a
viewer, ``ros2 topic echo``, the recorder) get ordinary messages: the bytes are the standard
encoding.

Layout (what rmw_fastrtps writes, checked against ``rclpy.serialization`` in the tests): plain
CDR (XCDR1), little-endian: the encapsulation header ``00 01 00 00``, then the fields in order,
each primitive aligned to its own size (8 at most) counted from the end of that header; a
string is a uint32 length (with the NUL), its bytes and a NUL; a sequence is a uint32 count and
its elements. Padding is written as zeros (rmw leaves it unset).

Readers return what the codec's decoders return for the same message and raise the same
``MessageError`` for a malformed one (they hand the fields to the codec's ``*_from_fields``,
which those decoders use too); bytes they do not read themselves (big-endian) go through rclpy.
"""
from __future__ import annotations

import math
import struct
import numpy as np

from arena_sim import codec

ENCAPSULATION_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_F64x7 = struct.Struct("<7d")
_F64x6 = struct.Struct("<6d")
_F32x7 = struct.Struct("<7f")
_COVARIANCE = bytes(36 * 8)
_POSE_BYTES = 56  # position (3 float64) + orientation (4 float64)


def _pad(offset: int, align: int) -> int:
    """Padding before a field of alignment ``align`` at ``offset`` (counted from the encapsulation end)."""
    return -(offset - 4) % align


def _string(text: str) -> bytes:
    raw = text.encode()
    return _U32.pack(len(raw) + 1) + raw + b"\x00"


def _header(stamp: int, frame_id: str) -> bytes:
    """A std_msgs/Header: the stamp (checked as codec.stamp_to_time), then the frame."""
    return _TIME.pack(*codec.stamp_parts(stamp)) + _string(frame_id)


class _Writer:
    """Appends aligned fields to a CDR buffer."""

    def __init__(self):
        self.buf = bytearray(ENCAPSULATION_LE)

    def put(self, data: bytes, align: int = 1) -> None:
        self.buf += bytes(_pad(len(self.buf), align))
        self.buf += data

    def header(self, stamp: int, frame_id: str) -> None:
        self.put(_header(stamp, frame_id), 4)


class _Reader:
    """Reads aligned fields from a little-endian CDR buffer; a short buffer is a MessageError."""

    def __init__(self, data: bytes, what: str):
        self.what = what
        self.buf = memoryview(data)
        self.pos = 4

    def take(self, fmt: struct.Struct, align: int) -> tuple:
        p = self.pos + _pad(self.pos, align)
        if p + fmt.size > len(self.buf):
            raise codec.MessageError(f"{self.what}: truncated CDR data ({len(self.buf)} bytes)")
        self.pos = p + fmt.size
        return fmt.unpack_from(self.buf, p)

    def string(self, decode: bool = True) -> str | None:
        """A string's text; with ``decode`` False it is only checked and skipped."""
        (n,) = self.take(_U32, 4)
        if n < 1 or self.pos + n > len(self.buf) or self.buf[self.pos + n - 1] != 0:
            raise codec.MessageError(f"{self.what}: malformed CDR string")
        text = None
        if decode:
            try:
                text = bytes(self.buf[self.pos:self.pos + n - 1]).decode()
            except UnicodeDecodeError:
                raise codec.MessageError(f"{self.what}: frame_id is not UTF-8") from None
        self.pos += n
        return text

    def header(self, decode: bool = True) -> tuple[int, int, str | None]:
        """(sec, nanosec, frame_id) of a std_msgs/Header."""
        sec, nanosec = self.take(_TIME, 4)
        return sec, nanosec, self.string(decode)

    def count(self, item_bytes: int) -> int:
        """A sequence's length, checked against the bytes left (``item_bytes`` per item at least)."""
        (n,) = self.take(_U32, 4)
        if n * item_bytes > len(self.buf) - self.pos:
            raise codec.MessageError(f"{self.what}: sequence of {n} does not fit in {len(self.buf)} bytes")
        return n


def _reader(data, what: str) -> _Reader | None:
    """A reader for little-endian CDR; None for bytes to hand to rclpy (other encapsulations)."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise codec.MessageError(f"{what}: expected serialized bytes, got {type(data).__name__}")
    if len(data) < 4:
        raise codec.MessageError(f"{what}: {len(data)} bytes is no CDR message")
    if bytes(data[:2]) == ENCAPSULATION_LE[:2]:
        return _Reader(data, what)
    return None


def _via_rclpy(data, msg_type):
    from rclpy.serialization import deserialize_message
    try:
        return deserialize_message(bytes(data), msg_type)
    except Exception as e:  # rclpy raises a bare RuntimeError/TypeError for bad bytes
        raise codec.MessageError(f"{msg_type.__name__}: cannot deserialize: {e}") from None


# --- nav_msgs/Path ----------------------------------------------------------------------
def path_bytes(path: np.ndarray, stamp: int, frame_id: str = codec.MAP_FRAME) -> bytes:
    """What ``serialize_message(codec.encode_path(path, stamp, frame_id))`` carries (padding zeroed).

    Every pose shares the path's header; each faces the next point (codec.encode_path's rule,
    with the same arithmetic).
    """
    pts, qz, qw = codec.path_orientations(path)
    header = _header(stamp, frame_id)
    n = len(pts)
    w = _Writer()
    w.put(header, 4)
    w.put(_U32.pack(n), 4)
    if n == 0:
        return bytes(w.buf)
    poses = np.zeros((n, 7), dtype="<f8")
    poses[:, 0], poses[:, 1], poses[:, 5], poses[:, 6] = pts[:, 0], pts[:, 1], qz, qw
    w.put(header, 4)
    w.put(poses[0].tobytes(), 8)
    if n > 1:
        # A pose ends with float64s, so every later one starts 8-aligned: they share one layout.
        record = len(header) + _pad(4 + len(header), 8) + _POSE_BYTES
        rest = np.zeros((n - 1, record), dtype=np.uint8)
        rest[:, :len(header)] = np.frombuffer(header, dtype=np.uint8)
        rest[:, record - _POSE_BYTES:] = poses[1:].view(np.uint8)
        w.put(rest.tobytes())
    return bytes(w.buf)


def path_from_bytes(data, what: str = "Path") -> tuple[np.ndarray, int]:
    """Serialized nav_msgs/Path -> what ``codec.decode_path`` returns for it."""
    r = _reader(data, what)
    if r is None:
        return codec.decode_path(_via_rclpy(data, codec.TOPICS["/plan"].msg_type))
    sec, nanosec, frame_id = r.header()
    n = r.count(8 + 5 + _POSE_BYTES)  # a pose: its stamp, a string (4 + at least 1), the floats
    pts = np.empty((n, 2))
    for k in range(n):
        if k == 1 and n - k >= _VECTORIZED_FROM:
            record = _shared_record(r, n - k)
            if record:  # the poses after the first share one layout: read their x, y at once
                rows = np.frombuffer(r.buf, dtype=np.uint8, count=(n - k) * record, offset=r.pos)
                rows = rows.reshape(n - k, record)[:, record - _POSE_BYTES:record - _POSE_BYTES + 16]
                pts[k:] = np.ascontiguousarray(rows).view("<f8")
                r.pos += (n - k) * record
                break
        r.header(decode=False)  # a pose's own stamp and frame: unused, as in codec.decode_path
        pts[k] = r.take(_F64x7, 8)[:2]
    return codec.path_from_fields(what, frame_id, pts, sec, nanosec)


_VECTORIZED_FROM = 8  # poses left: below this a loop is cheaper than numpy's set-up


def _shared_record(r: _Reader, count: int) -> int:
    """The size of each of the next ``count`` poses if they all have the layout of the next one, else 0.

    After a first pose every pose starts 8-aligned, so poses whose frame_ids have one length
    are laid out alike.
    """
    if _pad(r.pos, 8) or r.pos + 12 > len(r.buf):
        return 0
    (length,) = _U32.unpack_from(r.buf, r.pos + 8)
    record = 12 + length + _pad(4 + 12 + length, 8) + _POSE_BYTES
    if length < 1 or r.pos + count * record > len(r.buf):
        return 0
    words = np.frombuffer(r.buf, dtype="<u4", count=count * record // 4, offset=r.pos).reshape(count, record // 4)
    return record if (words[:, 2] == length).all() else 0


# --- nav_msgs/Odometry ------------------------------------------------------------------
def odom_bytes(obs, frame_id: str = codec.MAP_FRAME, child_frame_id: str = codec.BASE_FRAME) -> bytes:
    """What ``serialize_message(codec.encode_odom(obs))`` carries (covariances zero)."""
    w = _Writer()
    w.header(obs.stamp, frame_id)
    w.put(_string(child_frame_id), 4)
    x, y, th = obs.pose.tolist()
    w.put(_F64x7.pack(x, y, 0.0, 0.0, 0.0, math.sin(0.5 * th), math.cos(0.5 * th)), 8)  # yaw_to_quaternion
    w.put(_COVARIANCE)
    v, om = obs.velocity.tolist()
    w.put(_F64x6.pack(v, 0.0, 0.0, 0.0, 0.0, om) + _COVARIANCE)
    return bytes(w.buf)


def odom_from_bytes(data) -> tuple[np.ndarray, np.ndarray, int]:
    """Serialized nav_msgs/Odometry -> what ``codec.decode_odom`` returns for it."""
    r = _reader(data, "Odometry")
    if r is None:
        return codec.decode_odom(_via_rclpy(data, codec.TOPICS["/odom"].msg_type))
    sec, nanosec, frame_id = r.header()
    r.string(decode=False)  # child_frame_id
    x, y, _z, qx, qy, qz, qw = r.take(_F64x7, 8)
    r.pos += 36 * 8  # covariance
    v, _vy, _vz, _wx, _wy, w = r.take(_F64x6, 8)
    if r.pos + 36 * 8 > len(r.buf):
        raise codec.MessageError("Odometry: truncated CDR data")
    return codec.odom_from_fields(frame_id, x, y, qx, qy, qz, qw, v, w, sec, nanosec)


# --- sensor_msgs/LaserScan --------------------------------------------------------------
def scan_bytes(obs, scan_time: float = 0.0) -> bytes:
    """What ``serialize_message(codec.encode_scan(obs, scan_time))`` carries (no intensities)."""
    w = _Writer()
    w.header(obs.stamp, codec.SCAN_FRAME)
    n = int(obs.scan.size)
    w.put(_F32x7.pack(obs.angle_min, obs.angle_min + (n - 1) * obs.angle_increment, obs.angle_increment, 0.0,
                      scan_time, obs.range_min, obs.range_max), 4)
    w.put(_U32.pack(n), 4)
    w.put(np.ascontiguousarray(obs.scan, dtype="<f4").tobytes())
    w.put(_U32.pack(0), 4)
    return bytes(w.buf)


def scan_from_bytes(data) -> codec.Scan:
    """Serialized sensor_msgs/LaserScan -> what ``codec.decode_scan`` returns for it."""
    r = _reader(data, "LaserScan")
    if r is None:
        return codec.decode_scan(_via_rclpy(data, codec.TOPICS["/scan"].msg_type))
    sec, nanosec, frame_id = r.header()
    angle_min, _angle_max, angle_increment, _time_increment, _scan_time, range_min, range_max = r.take(_F32x7, 4)
    n = r.count(4)
    ranges = np.frombuffer(r.buf, dtype="<f4", count=n, offset=r.pos)
    r.pos += 4 * n
    r.count(4)  # intensities: not used, but a truncated message is malformed
    return codec.scan_from_fields(frame_id, ranges, angle_min, angle_increment, range_min, range_max, sec, nanosec)


# --- geometry_msgs/PoseStamped (/subgoal, /goal_pose) -----------------------------------
def pose_bytes(pose, stamp: int, frame_id: str = codec.MAP_FRAME) -> bytes:
    """What ``serialize_message(codec.encode_pose(pose, stamp, frame_id))`` carries."""
    x, y, yaw = codec.pose_values(pose)
    w = _Writer()
    w.header(stamp, frame_id)
    w.put(_F64x7.pack(x, y, 0.0, 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)), 8)  # yaw_to_quaternion
    return bytes(w.buf)


def pose_from_bytes(data, what: str = "PoseStamped") -> tuple[np.ndarray, int]:
    """Serialized PoseStamped -> what ``codec.decode_pose`` returns for it."""
    r = _reader(data, what)
    if r is None:
        return codec.decode_pose(_via_rclpy(data, codec.TOPICS["/subgoal"].msg_type), what)
    sec, nanosec, frame_id = r.header()
    x, y, _z, qx, qy, qz, qw = r.take(_F64x7, 8)
    return codec.pose_from_fields(what, frame_id, x, y, qx, qy, qz, qw, sec, nanosec)


# --- geometry_msgs/TwistStamped (/cmd_vel) ----------------------------------------------
def command_bytes(v: float, w: float, stamp: int) -> bytes:
    """What ``serialize_message(codec.encode_command(v, w, stamp))`` carries."""
    out = _Writer()
    out.header(stamp, codec.BASE_FRAME)
    out.put(_F64x6.pack(float(v), 0.0, 0.0, 0.0, 0.0, float(w)), 8)
    return bytes(out.buf)


def command_from_bytes(data) -> tuple[float, float, int]:
    """Serialized TwistStamped -> what ``codec.decode_command`` returns for it."""
    r = _reader(data, "cmd_vel")
    if r is None:
        return codec.decode_command(_via_rclpy(data, codec.TOPICS["/cmd_vel"].msg_type))
    sec, nanosec, _frame_id = r.header(decode=False)  # any frame: codec.decode_command checks none
    v, _vy, _vz, _wx, _wy, w = r.take(_F64x6, 8)
    return codec.command_from_fields(v, w, sec, nanosec)


# --- rosgraph_msgs/Clock ----------------------------------------------------------------
def clock_bytes(stamp: int) -> bytes:
    """What ``serialize_message(codec.encode_clock(stamp))`` carries."""
    return ENCAPSULATION_LE + _TIME.pack(*codec.stamp_parts(stamp))


def stamp_of(data, what: str) -> int:
    """The header stamp of any serialized stamped message (its first field), for lockstep bookkeeping."""
    r = _reader(data, what)
    if r is None:
        raise codec.MessageError(f"{what}: only little-endian CDR is read here")
    return codec.stamp_ns(*r.take(_TIME, 4))


# --- headless mode: the observation, plans and command through the same bytes ----------
def roundtrip_observation(obs):
    """The observation as a lockstep node assembles it from /odom, /scan, /goal_pose (+ /subgoal,
    /local_plan, /obstacles when ``obs`` carries them), through the bytes the wire carries."""
    t = obs.stamp
    goal = pose_from_bytes(pose_bytes(np.asarray(obs.goal, dtype=float)[:2], t), "goal")[0][:2]
    return codec.assemble_observation(
        odom_from_bytes(odom_bytes(obs)), scan_from_bytes(scan_bytes(obs)), goal,
        subgoal=None if obs.subgoal is None else pose_from_bytes(
            pose_bytes(np.asarray(obs.subgoal, dtype=float)[:2], t), "subgoal"),
        local_plan=None if obs.local_plan is None else path_from_bytes(path_bytes(obs.local_plan, t)),
        obstacles=None if obs.obstacles is None else codec.decode_obstacles(codec.encode_obstacles(obs.obstacles, t)))


def roundtrip_command(v: float, w: float, stamp: int) -> tuple[float, float]:
    """(v, w) as the simulator decodes them from /cmd_vel."""
    return command_from_bytes(command_bytes(v, w, stamp))[:2]


def roundtrip_plan(path: np.ndarray, stamp: int = 0) -> np.ndarray:
    """(N, 2) path as received over nav_msgs/Path."""
    return path_from_bytes(path_bytes(path, stamp))[0]


def roundtrip_pose(pose, stamp: int = 0) -> np.ndarray:
    """(x, y) or (x, y, theta) as received over PoseStamped (same shape back)."""
    p = np.asarray(pose, dtype=float).ravel()
    return pose_from_bytes(pose_bytes(p, stamp))[0][: p.size]


# /obstacles stays a message: the local-planner node takes it as a PointCloud2.
roundtrip_obstacles = codec.roundtrip_obstacles
