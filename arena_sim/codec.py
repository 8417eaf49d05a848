"""The one codec: every ROS message of the topic table <-> core types.

Every node converts messages here or in ``arena_sim.cdr`` (the per-step messages as serialized
bytes, read and written with the checks of this module), and the headless runner passes its
observations, plans and commands through round trips that equal the ``roundtrip_*`` helpers
here (encode -> decode through the message classes) bit for bit. So both modes see the same
rounding: float32 scan ranges and LaserScan angles, float32 obstacle states, yaw -> quaternion
-> yaw, float32 map resolution. Encoders round float32 fields themselves, so a message holds
exactly what a DDS hop delivers and CDR serialization changes nothing (``wire`` proves it in the
tests; skipping it keeps these round trips fast: a 30-pose Path takes ~0.5 ms to deserialize).

Conventions (REP-103/105/117): SI units; poses in the ``map`` frame (perfect
localisation, no tf); the scan in ``base_scan`` (coincident with ``base_link``); commands
in ``base_link``. Time is integer nanoseconds (``stamp``), carried in
``builtin_interfaces/Time``.

Malformed input raises ``MessageError`` (an ``ArenaError``) with a one-line reason; a node
logs it and keeps running.
"""
from __future__ import annotations

import array
import json
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterable, Mapping

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, TwistStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan, PointCloud2, PointField
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from arena_sim import events
from arena_sim.errors import ArenaError
from arena_sim.types import Observation

if TYPE_CHECKING:  # World pulls in scipy (~1 s); only decode_map needs it at run time
    from arena_sim.world import World

MAP_FRAME = "map"
BASE_FRAME = "base_link"
SCAN_FRAME = "base_scan"
EVENT_SCHEMA = events.EVENT_SCHEMA
_NS = 1_000_000_000
_INT32_MAX = 2**31 - 1


class MessageError(ArenaError):
    """A received message (or event) is malformed: wrong frame, shape, non-finite value, bad JSON."""


# --- QoS and the topic table -----------------------------------------------------------
QOS_DEFAULT = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
QOS_LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
QOS_EVENTS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


@dataclass(frozen=True)
class Topic:
    name: str
    msg_type: type
    qos: QoSProfile


# ARCHITECTURE.md's topic table: publishers and subscribers use these profiles on both ends.
TOPICS: dict[str, Topic] = {t.name: t for t in (
    Topic("/clock", Clock, QOS_DEFAULT),
    Topic("/map", OccupancyGrid, QOS_LATCHED),
    Topic("/scan", LaserScan, QOS_DEFAULT),
    Topic("/odom", Odometry, QOS_DEFAULT),
    Topic("/goal_pose", PoseStamped, QOS_LATCHED),
    Topic("/plan", Path, QOS_LATCHED),
    Topic("/subgoal", PoseStamped, QOS_DEFAULT),
    Topic("/local_plan", Path, QOS_DEFAULT),
    Topic("/cmd_vel", TwistStamped, QOS_DEFAULT),
    Topic("/obstacles", PointCloud2, QOS_DEFAULT),
    Topic("/obstacles/markers", MarkerArray, QOS_DEFAULT),
    Topic("/arena/events", String, QOS_EVENTS),
)}


def qos_for(topic: str) -> QoSProfile:
    """The QoS profile of a topic of the table (``KeyError`` for others)."""
    return TOPICS[topic].qos


# --- time and angles -------------------------------------------------------------------
def stamp_to_time(stamp: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time. Raises MessageError if negative or too large."""
    sec, nanosec = stamp_parts(stamp)
    return Time(sec=sec, nanosec=nanosec)


def stamp_parts(stamp: int) -> tuple[int, int]:
    """Integer nanoseconds -> (sec, nanosec) of a builtin_interfaces/Time (checked as stamp_to_time)."""
    if isinstance(stamp, (bool, float)) or not isinstance(stamp, (int, np.integer)):
        raise MessageError(f"stamp {stamp!r} must be integer nanoseconds")
    stamp = int(stamp)
    if stamp < 0 or stamp // _NS > _INT32_MAX:
        raise MessageError(f"stamp {stamp} ns outside [0, 2^31 s)")
    return stamp // _NS, stamp % _NS


def time_to_stamp(t: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return stamp_ns(t.sec, t.nanosec)


def stamp_ns(sec: int, nanosec: int) -> int:
    """A Time's (sec, nanosec) -> integer nanoseconds; MessageError if sec is negative."""
    if sec < 0:
        raise MessageError(f"stamp sec={sec} is negative")
    return int(sec) * _NS + int(nanosec)


def yaw_to_quaternion(yaw: float) -> Quaternion:
    """Rotation about z by ``yaw`` [rad]."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def quaternion_to_yaw(q: Quaternion) -> float:
    """Yaw [rad] in (-pi, pi] of a quaternion; raises MessageError for a zero or non-finite one."""
    return yaw_of(q.x, q.y, q.z, q.w)


def yaw_of(x: float, y: float, z: float, w: float) -> float:
    """quaternion_to_yaw of the quaternion (x, y, z, w)."""
    n2 = sum(v * v for v in (x, y, z, w))
    if not math.isfinite(n2) or n2 < 1e-12:
        raise MessageError(f"quaternion {(x, y, z, w)} is not a rotation")
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _f32(x: float) -> float:
    """The float32 value a float32 message field carries on the wire."""
    return float(np.float32(x))


def _check_frame(msg_name: str, frame_id: str, allowed: tuple[str, ...]) -> None:
    if frame_id not in allowed:
        raise MessageError(f"{msg_name}: frame_id '{frame_id}' must be one of {', '.join(repr(a) for a in allowed)}")


def _finite(msg_name: str, what: str, *values: float) -> None:
    if not all(math.isfinite(v) for v in values):
        raise MessageError(f"{msg_name}: {what} {values} is not finite")


# --- /clock ----------------------------------------------------------------------------
def encode_clock(stamp: int) -> Clock:
    return Clock(clock=stamp_to_time(stamp))


def decode_clock(msg: Clock) -> int:
    return time_to_stamp(msg.clock)


# --- poses: /goal_pose, /subgoal -------------------------------------------------------
def encode_pose(pose: Iterable[float], stamp: int, frame_id: str = MAP_FRAME) -> PoseStamped:
    """(x, y) or (x, y, theta) in ``frame_id`` -> PoseStamped (theta 0 for a 2-D point)."""
    x, y, yaw = pose_values(pose)
    msg = PoseStamped()
    msg.header.stamp = stamp_to_time(stamp)
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y = x, y
    msg.pose.orientation = yaw_to_quaternion(yaw)
    return msg


def pose_values(pose: Iterable[float]) -> tuple[float, float, float]:
    """(x, y) or (x, y, theta) -> (x, y, theta), theta 0 for a 2-D point; MessageError for another shape."""
    p = np.asarray(pose, dtype=float).ravel()
    if p.shape not in ((2,), (3,)):
        raise MessageError(f"pose must be (x, y) or (x, y, theta), got shape {p.shape}")
    return float(p[0]), float(p[1]), float(p[2]) if p.size == 3 else 0.0


def decode_pose(msg: PoseStamped, what: str = "PoseStamped") -> tuple[np.ndarray, int]:
    """PoseStamped in ``map`` -> ((x, y, theta), stamp)."""
    p, q, t = msg.pose.position, msg.pose.orientation, msg.header.stamp
    return pose_from_fields(what, msg.header.frame_id, p.x, p.y, q.x, q.y, q.z, q.w, t.sec, t.nanosec)


def pose_from_fields(what: str, frame_id: str, x: float, y: float, qx: float, qy: float, qz: float, qw: float,
                     sec: int, nanosec: int) -> tuple[np.ndarray, int]:
    """decode_pose of a PoseStamped with these fields (position z unused)."""
    _check_frame(what, frame_id, (MAP_FRAME,))
    _finite(what, "position", x, y)
    return np.array([x, y, yaw_of(qx, qy, qz, qw)]), stamp_ns(sec, nanosec)


def encode_goal(goal: Iterable[float], stamp: int) -> PoseStamped:
    """Goal (x, y) in ``map`` -> PoseStamped for /goal_pose."""
    return encode_pose(np.asarray(goal, dtype=float)[:2], stamp)


def decode_goal(msg: PoseStamped) -> np.ndarray:
    """/goal_pose or /subgoal -> (x, y)."""
    return decode_pose(msg, "goal")[0][:2]


encode_subgoal = encode_goal
decode_subgoal = decode_goal


# --- paths: /plan, /local_plan ---------------------------------------------------------
def path_orientations(path: np.ndarray) -> tuple[np.ndarray, list, list]:
    """(N, 2) points, checked, and the quaternion (z, w) of each pose: facing the next point
    (the last one keeps the previous heading)."""
    pts = np.asarray(path, dtype=float)
    if pts.ndim != 2 or pts.shape[1] < 2:
        raise MessageError(f"path must be (N, 2), got shape {pts.shape}")
    pts = pts[:, :2]
    if not np.isfinite(pts).all():
        raise MessageError("path: non-finite point")
    if len(pts) > 1:
        d = np.diff(pts, axis=0)
        yaws = np.arctan2(d[:, 1], d[:, 0])
        yaws = np.append(yaws, yaws[-1])
    else:
        yaws = np.zeros(len(pts))
    return pts, np.sin(0.5 * yaws).tolist(), np.cos(0.5 * yaws).tolist()


def encode_path(path: np.ndarray, stamp: int, frame_id: str = MAP_FRAME) -> Path:
    """(N, 2) points [m] -> nav_msgs/Path; each pose faces the next point (for viewers).

    The poses share the path's header object (same stamp and frame). They are built by
    filling the message slots directly (``object.__new__``): rosidl's constructors and
    checked setters cost about 40 us per pose here; the values are checked here instead
    (finite floats). The nodes on the lockstep path publish ``arena_sim.cdr.path_bytes``.
    """
    pts, qzs, qws = path_orientations(path)
    msg = Path()
    msg.header.stamp = stamp_to_time(stamp)
    msg.header.frame_id = frame_id
    header, new = msg.header, object.__new__
    poses = []
    for (x, y), qz, qw in zip(pts.tolist(), qzs, qws):
        position = new(Point)
        position._x, position._y, position._z, position._check_fields = x, y, 0.0, False
        orientation = new(Quaternion)
        orientation._x, orientation._y, orientation._z, orientation._w = 0.0, 0.0, qz, qw
        orientation._check_fields = False
        pose = new(Pose)
        pose._position, pose._orientation, pose._check_fields = position, orientation, False
        ps = new(PoseStamped)
        ps._header, ps._pose, ps._check_fields = header, pose, False
        poses.append(ps)
    msg.poses = poses
    return msg


def decode_path(msg: Path) -> tuple[np.ndarray, int]:
    """nav_msgs/Path in ``map`` -> ((N, 2) points, stamp)."""
    pts = np.array([(p.pose.position.x, p.pose.position.y) for p in msg.poses], dtype=float).reshape(-1, 2)
    t = msg.header.stamp
    return path_from_fields("Path", msg.header.frame_id, pts, t.sec, t.nanosec)


def path_from_fields(what: str, frame_id: str, pts: np.ndarray, sec: int, nanosec: int) -> tuple[np.ndarray, int]:
    """decode_path of a Path with this frame and stamp whose poses hold ``pts``: checked (frame
    ``map``, finite)."""
    _check_frame(what, frame_id, (MAP_FRAME,))
    if not np.isfinite(pts).all():
        raise MessageError(f"{what}: non-finite point")
    return pts, stamp_ns(sec, nanosec)


# --- commands: /cmd_vel ----------------------------------------------------------------
def encode_command(v: float, w: float, stamp: int) -> TwistStamped:
    """(v [m/s], w [rad/s]) answering the observation stamped ``stamp`` -> TwistStamped."""
    msg = TwistStamped()
    msg.header.stamp = stamp_to_time(stamp)
    msg.header.frame_id = BASE_FRAME
    msg.twist.linear.x = float(v)
    msg.twist.angular.z = float(w)
    return msg


def decode_command(msg: TwistStamped) -> tuple[float, float, int]:
    """TwistStamped -> (v, w, stamp). Only linear.x and angular.z matter (diff drive)."""
    t = msg.header.stamp
    return command_from_fields(msg.twist.linear.x, msg.twist.angular.z, t.sec, t.nanosec)


def command_from_fields(v: float, w: float, sec: int, nanosec: int) -> tuple[float, float, int]:
    """decode_command of a TwistStamped with linear.x = v, angular.z = w and this stamp."""
    _finite("cmd_vel", "command (v, w)", v, w)
    return float(v), float(w), stamp_ns(sec, nanosec)


# --- robot state: /odom and /scan ------------------------------------------------------
def encode_odom(obs: Observation) -> Odometry:
    """Ground-truth pose in ``map`` and body velocity (v, w) in ``base_link``."""
    msg = Odometry()
    msg.header.stamp = stamp_to_time(obs.stamp)
    msg.header.frame_id = MAP_FRAME
    msg.child_frame_id = BASE_FRAME
    x, y, th = obs.pose.tolist()
    p = msg.pose.pose
    p.position.x, p.position.y = x, y
    p.orientation.z, p.orientation.w = math.sin(0.5 * th), math.cos(0.5 * th)  # yaw_to_quaternion
    v, w = obs.velocity.tolist()
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = v, w
    return msg


def decode_odom(msg: Odometry) -> tuple[np.ndarray, np.ndarray, int]:
    """Odometry -> (pose (x, y, theta), velocity (v, w), stamp)."""
    p, q, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.header.stamp
    return odom_from_fields(msg.header.frame_id, p.x, p.y, q.x, q.y, q.z, q.w, msg.twist.twist.linear.x,
                            msg.twist.twist.angular.z, t.sec, t.nanosec)


def odom_from_fields(frame_id: str, x: float, y: float, qx: float, qy: float, qz: float, qw: float, v: float,
                     w: float, sec: int, nanosec: int) -> tuple[np.ndarray, np.ndarray, int]:
    """decode_odom of an Odometry with these fields (the rest unused)."""
    _check_frame("Odometry", frame_id, (MAP_FRAME,))
    _finite("Odometry", "position", x, y)
    _finite("Odometry", "velocity", v, w)
    return np.array([x, y, yaw_of(qx, qy, qz, qw)]), np.array([v, w]), stamp_ns(sec, nanosec)


@dataclass(frozen=True)
class Scan:
    stamp: int
    ranges: np.ndarray  # (beams,) float32, REP-117
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float


def encode_scan(obs: Observation, scan_time: float = 0.0) -> LaserScan:
    """The observation's ranges (float32, ``+inf`` = no return) -> LaserScan in ``base_scan``."""
    msg = LaserScan()
    msg.header.stamp = stamp_to_time(obs.stamp)
    msg.header.frame_id = SCAN_FRAME
    n = int(obs.scan.size)
    msg.angle_min = _f32(obs.angle_min)
    msg.angle_increment = _f32(obs.angle_increment)
    msg.angle_max = _f32(obs.angle_min + (n - 1) * obs.angle_increment)
    msg.scan_time = _f32(scan_time)
    msg.range_min = _f32(obs.range_min)
    msg.range_max = _f32(obs.range_max)
    # array.array is taken as is; a numpy array would be range-checked element by element.
    msg.ranges = array.array("f", np.ascontiguousarray(obs.scan, dtype=np.float32).tobytes())
    return msg


def decode_scan(msg: LaserScan) -> Scan:
    """LaserScan -> Scan (ranges copied as float32)."""
    t = msg.header.stamp
    return scan_from_fields(msg.header.frame_id, msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min,
                            msg.range_max, t.sec, t.nanosec)


def scan_from_fields(frame_id: str, ranges, angle_min: float, angle_increment: float, range_min: float,
                     range_max: float, sec: int, nanosec: int) -> Scan:
    """decode_scan of a LaserScan with these fields; ``ranges`` any float32 buffer (copied)."""
    _check_frame("LaserScan", frame_id, (SCAN_FRAME, BASE_FRAME))
    ranges = np.frombuffer(ranges, dtype=np.float32).copy() if len(ranges) else np.zeros(0, np.float32)
    if ranges.size == 0:
        raise MessageError("LaserScan: no ranges")
    _finite("LaserScan", "angle_min/angle_increment/range_max", angle_min, angle_increment, range_max)
    if angle_increment == 0.0 or not range_max > 0.0:
        raise MessageError(f"LaserScan: angle_increment {angle_increment} and range_max {range_max} must be > 0")
    return Scan(stamp_ns(sec, nanosec), ranges, float(angle_min), float(angle_increment),
                float(range_min), float(range_max))


# --- ground-truth obstacles: /obstacles ------------------------------------------------
OBSTACLE_FIELDS = ("x", "y", "vx", "vy", "radius")


def encode_obstacles(obstacles: np.ndarray | None, stamp: int) -> PointCloud2:
    """(k, 5) x, y, vx, vy, radius [m, m/s] in ``map`` -> PointCloud2 (float32 fields)."""
    arr = np.zeros((0, 5)) if obstacles is None else np.asarray(obstacles, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 5:
        raise MessageError(f"obstacles must be (k, 5), got shape {arr.shape}")
    data = np.ascontiguousarray(arr, dtype="<f4")
    msg = PointCloud2()
    msg.header.stamp = stamp_to_time(stamp)
    msg.header.frame_id = MAP_FRAME
    msg.height, msg.width = 1, int(arr.shape[0])
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, n in enumerate(OBSTACLE_FIELDS)]
    msg.is_bigendian = False
    msg.point_step = 20
    msg.row_step = 20 * msg.width
    msg.data = array.array("B", data.tobytes())
    msg.is_dense = True
    return msg


def decode_obstacles(msg: PointCloud2) -> tuple[np.ndarray, int]:
    """PointCloud2 with float32 fields x, y, vx, vy, radius -> ((k, 5) float64, stamp)."""
    _check_frame("PointCloud2", msg.header.frame_id, (MAP_FRAME,))
    fields = {f.name: f for f in msg.fields}
    missing = [n for n in OBSTACLE_FIELDS if n not in fields]
    if missing:
        raise MessageError(f"PointCloud2: missing field(s) {', '.join(missing)} (need {', '.join(OBSTACLE_FIELDS)})")
    for n in OBSTACLE_FIELDS:
        if fields[n].datatype != PointField.FLOAT32 or fields[n].offset + 4 > msg.point_step:
            raise MessageError(f"PointCloud2: field '{n}' must be FLOAT32 inside point_step {msg.point_step}")
    k = int(msg.width) * int(msg.height)
    raw = bytes(msg.data)
    if len(raw) < k * msg.point_step or (msg.height > 1 and msg.row_step < msg.width * msg.point_step):
        raise MessageError(f"PointCloud2: data has {len(raw)} bytes, {k} points of {msg.point_step} need more")
    end = ">" if msg.is_bigendian else "<"
    dtype = np.dtype({"names": list(OBSTACLE_FIELDS), "formats": [end + "f4"] * 5,
                      "offsets": [fields[n].offset for n in OBSTACLE_FIELDS], "itemsize": msg.point_step})
    rows = [np.frombuffer(raw, dtype=dtype, count=msg.width, offset=r * msg.row_step) for r in range(msg.height)]
    pts = np.concatenate(rows) if rows else np.zeros(0, dtype=dtype)
    out = np.stack([pts[n].astype(np.float64) for n in OBSTACLE_FIELDS], axis=1).reshape(-1, 5)
    if not np.isfinite(out).all():
        raise MessageError("PointCloud2: non-finite obstacle state")
    return out, time_to_stamp(msg.header.stamp)


def obstacle_markers(obstacles: np.ndarray, stamp: int, height: float = 0.5) -> MarkerArray:
    """Obstacles as cylinders for viewers; a leading DELETEALL clears last step's markers."""
    t = stamp_to_time(stamp)
    clear = Marker(action=Marker.DELETEALL, ns="obstacles")
    clear.header.frame_id = MAP_FRAME
    clear.header.stamp = t
    markers = [clear]
    for i, (x, y, _vx, _vy, r) in enumerate(np.asarray(obstacles, dtype=float).reshape(-1, 5).tolist()):
        m = Marker(ns="obstacles", id=i, type=Marker.CYLINDER, action=Marker.ADD)
        m.header.frame_id = MAP_FRAME
        m.header.stamp = t
        m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, 0.5 * height
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = 2.0 * r
        m.scale.z = height
        m.color.r, m.color.g, m.color.b, m.color.a = 0.9, 0.3, 0.1, 0.9
        markers.append(m)
    return MarkerArray(markers=markers)


# --- the map: /map ---------------------------------------------------------------------
def encode_map(world: "World", stamp: int = 0) -> OccupancyGrid:
    """World -> OccupancyGrid: 100 = occupied (walls and unknown), 0 = free; row 0 = smallest y."""
    msg = OccupancyGrid()
    msg.header.stamp = stamp_to_time(stamp)
    msg.header.frame_id = MAP_FRAME
    h, w = world.occupied.shape
    msg.info.map_load_time = msg.header.stamp
    msg.info.resolution = _f32(world.resolution)
    msg.info.width, msg.info.height = int(w), int(h)
    msg.info.origin.position.x, msg.info.origin.position.y = float(world.origin[0]), float(world.origin[1])
    msg.info.origin.orientation.w = 1.0
    msg.data = array.array("b", np.where(world.occupied, 100, 0).astype(np.int8).tobytes())
    return msg


def decode_map(msg: OccupancyGrid, name: str = "map") -> "World":
    """OccupancyGrid -> World. Cells >= 50 or unknown (-1) are occupied.

    The resolution travels as float32; it is decoded to the shortest decimal that round-trips
    float32, so a map's 0.05 m comes back as exactly 0.05.
    """
    _check_frame("OccupancyGrid", msg.header.frame_id, (MAP_FRAME,))
    info = msg.info
    w, h = int(info.width), int(info.height)
    if w < 1 or h < 1 or len(msg.data) != w * h:
        raise MessageError(f"OccupancyGrid: data has {len(msg.data)} cells, width x height = {w} x {h}")
    res = float(str(np.float32(info.resolution)))  # numpy prints the shortest float32 round-trip
    if not (math.isfinite(res) and res > 0):
        raise MessageError(f"OccupancyGrid: resolution {info.resolution} must be > 0")
    o = info.origin
    _finite("OccupancyGrid", "origin", o.position.x, o.position.y)
    if abs(quaternion_to_yaw(o.orientation)) > 1e-9:
        raise MessageError("OccupancyGrid: only an origin with yaw 0 is supported")
    from arena_sim.world import World

    data = np.frombuffer(msg.data, dtype=np.int8).reshape(h, w)
    return World(occupied=(data >= 50) | (data < 0), resolution=res,
                 origin=(float(o.position.x), float(o.position.y)), name=name, source="/map")


# --- a whole observation ---------------------------------------------------------------
def observation_from_messages(odom: Odometry, scan: LaserScan, goal: PoseStamped,
                              subgoal: PoseStamped | None = None, local_plan: Path | None = None,
                              obstacles: PointCloud2 | None = None) -> Observation:
    """Assemble an Observation from the messages of one step t_k (the odom stamp).

    Raises MessageError if scan, subgoal, local plan or obstacles carry another stamp than
    odom (lockstep answers belong to exactly one step).
    """
    return assemble_observation(
        decode_odom(odom), decode_scan(scan), goal,
        subgoal=None if subgoal is None else decode_pose(subgoal, "subgoal"),
        local_plan=None if local_plan is None else decode_path(local_plan),
        obstacles=None if obstacles is None else decode_obstacles(obstacles))


def assemble_observation(odom: tuple, scan: Scan, goal, subgoal: tuple | None = None,
                         local_plan: tuple | None = None, obstacles: tuple | None = None) -> Observation:
    """An Observation from the decoded parts of one step t_k (the odom stamp): ``odom`` as
    decode_odom returns it, ``scan`` a Scan, ``goal`` a /goal_pose message or its decoded (x, y);
    ``subgoal``, ``local_plan``, ``obstacles`` as decode_pose, decode_path, decode_obstacles return
    them ((value, stamp)). MessageError if a part carries another stamp than odom."""
    pose, vel, stamp = odom
    parts = {"scan": scan.stamp}
    sg = lp = ob = None
    if subgoal is not None:
        sg, parts["subgoal"] = subgoal[0][:2], subgoal[1]
    if local_plan is not None:
        lp, parts["local_plan"] = local_plan
    if obstacles is not None:
        ob, parts["obstacles"] = obstacles
    for what, s in parts.items():
        if s != stamp:
            raise MessageError(f"{what} stamped {s} ns does not match odom stamp {stamp} ns")
    goal_xy = decode_goal(goal) if isinstance(goal, PoseStamped) else np.array(goal, dtype=float)
    return Observation(stamp=stamp, pose=pose, velocity=vel, scan=scan.ranges, angle_min=scan.angle_min,
                       angle_increment=scan.angle_increment, range_max=scan.range_max, goal=goal_xy,
                       subgoal=sg, local_plan=lp, obstacles=ob, range_min=scan.range_min)


# --- events: /arena/events -------------------------------------------------------------
def validate_event(ev: Any) -> dict:
    """Check an event against schema arena.event/1 (arena_sim.events); return it, or raise
    MessageError naming the flaw."""
    try:
        return events.validate_event(ev)
    except events.MalformedEvent as e:
        raise MessageError(str(e)) from None


def _json_default(o: Any):
    # Producers should emit plain types; accept numpy scalars/arrays so a stray one is not fatal.
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON-serialisable")


def encode_event(ev: Mapping) -> String:
    """Validated event dict -> std_msgs/String with one compact JSON object."""
    try:
        text = json.dumps(ev, default=_json_default, allow_nan=False, separators=(",", ":"))
    except (TypeError, ValueError) as e:
        raise MessageError(f"event {ev.get('type')!r} is not JSON-serialisable: {e}") from None
    validate_event(json.loads(text))
    return String(data=text)


def decode_event(msg: String | str) -> dict:
    """std_msgs/String (or its text) -> validated event dict; MessageError if malformed."""
    text = msg.data if isinstance(msg, String) else msg
    try:
        ev = json.loads(text)
    except (json.JSONDecodeError, TypeError) as e:
        raise MessageError(f"event is not valid JSON: {e}") from None
    return validate_event(ev)


# --- round trips (headless mode: the same rounding as the wire) ------------------------
def wire(msg):
    """Serialize to CDR and back: exactly what a DDS hop does to a message."""
    return deserialize_message(serialize_message(msg), type(msg))


def roundtrip_observation(obs: Observation) -> Observation:
    """The observation as a ROS node assembles it from /odom, /scan, /goal_pose (+ /subgoal,
    /local_plan, /obstacles when ``obs`` carries them)."""
    t = obs.stamp
    return observation_from_messages(
        encode_odom(obs), encode_scan(obs), encode_goal(obs.goal, t),
        subgoal=None if obs.subgoal is None else encode_subgoal(obs.subgoal, t),
        local_plan=None if obs.local_plan is None else encode_path(obs.local_plan, t),
        obstacles=None if obs.obstacles is None else encode_obstacles(obs.obstacles, t))


def roundtrip_command(v: float, w: float, stamp: int) -> tuple[float, float]:
    """(v, w) as the simulator decodes them from /cmd_vel."""
    v2, w2, _ = decode_command(encode_command(v, w, stamp))
    return v2, w2


def roundtrip_plan(path: np.ndarray, stamp: int = 0) -> np.ndarray:
    """(N, 2) path as received over nav_msgs/Path."""
    return decode_path(encode_path(path, stamp))[0]


def roundtrip_pose(pose: Iterable[float], stamp: int = 0) -> np.ndarray:
    """(x, y) or (x, y, theta) as received over PoseStamped (same shape back)."""
    p = np.asarray(pose, dtype=float).ravel()
    return decode_pose(encode_pose(p, stamp))[0][: p.size]


def roundtrip_obstacles(obstacles: np.ndarray, stamp: int = 0) -> np.ndarray:
    """(k, 5) obstacles as received over /obstacles (float32 rounding)."""
    return decode_obstacles(encode_obstacles(obstacles, stamp))[0]


def roundtrip_world(world: "World") -> "World":
    """The World as the global planner decodes it from /map."""
    return decode_map(encode_map(world), name=world.name)
