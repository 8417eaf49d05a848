"""The wire's effect on each value, computed directly: what the headless suites round-trip through.

A lockstep node sees its inputs as the serialized messages carry them (``arena_sim.cdr``): the
scan ranges, scan angles and obstacle states rounded to float32, the yaw passed through a
quaternion (yaw -> (sin, cos) of half of it -> atan2), every float64 as it was. Building and
reading those bytes costs about 0.1 ms per control step; these functions apply the same
roundings with the same arithmetic and checks (the codec's helpers) and nothing else.
test/test_wire_values.py holds them bit-identical to the message and byte round trips on
random inputs, and a suite's episode rows identical to those of the byte round trips, so a sweep
may use either (``CellSpec.wire``); comparisons with ROS mode use the bytes.
"""
from __future__ import annotations

import math

import numpy as np

from arena_sim import codec
from arena_sim.types import Observation


def _yaw(theta: float) -> float:
    """theta as it comes back from a quaternion (codec.yaw_to_quaternion, then quaternion_to_yaw)."""
    return codec.yaw_of(0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta))


def _point(xy, stamp: int, what: str) -> np.ndarray:
    """A goal or subgoal as decode_goal gives it after encode_goal."""
    codec.stamp_to_time(stamp)
    x, y, _ = codec.pose_values(np.asarray(xy, dtype=float)[:2])
    codec._finite(what, "position", x, y)
    return np.array([x, y])


def roundtrip_observation(obs: Observation) -> Observation:
    """cdr.roundtrip_observation's result, without the bytes."""
    codec.stamp_to_time(obs.stamp)
    x, y, th = obs.pose.tolist()
    codec._finite("Odometry", "position", x, y)
    v, w = obs.velocity.tolist()
    codec._finite("Odometry", "velocity", v, w)
    scan = np.array(obs.scan, dtype=np.float32)
    if scan.size == 0:
        raise codec.MessageError("LaserScan: no ranges")
    angle_min, angle_increment = codec._f32(obs.angle_min), codec._f32(obs.angle_increment)
    range_min, range_max = codec._f32(obs.range_min), codec._f32(obs.range_max)
    codec._finite("LaserScan", "angle_min/angle_increment/range_max", angle_min, angle_increment, range_max)
    if angle_increment == 0.0 or not range_max > 0.0:
        raise codec.MessageError(f"LaserScan: angle_increment {angle_increment} and range_max {range_max} must be > 0")
    t = obs.stamp
    return Observation(
        stamp=t, pose=np.array([x, y, _yaw(th)]), velocity=np.array([v, w]), scan=scan, angle_min=angle_min,
        angle_increment=angle_increment, range_max=range_max, goal=_point(obs.goal, t, "goal"),
        subgoal=None if obs.subgoal is None else _point(obs.subgoal, t, "subgoal"),
        local_plan=None if obs.local_plan is None else roundtrip_plan(obs.local_plan, t),
        obstacles=None if obs.obstacles is None else roundtrip_obstacles(obs.obstacles, t), range_min=range_min)


def roundtrip_command(v: float, w: float, stamp: int) -> tuple[float, float]:
    """(v, w) as the simulator decodes them from /cmd_vel."""
    codec.stamp_to_time(stamp)
    v, w = float(v), float(w)
    codec._finite("cmd_vel", "command (v, w)", v, w)
    return v, w


def roundtrip_plan(path: np.ndarray, stamp: int = 0) -> np.ndarray:
    """(N, 2) path as received over nav_msgs/Path: the same float64 points, checked."""
    codec.stamp_to_time(stamp)
    return np.array(codec.path_orientations(path)[0], dtype=float).reshape(-1, 2)


def roundtrip_pose(pose, stamp: int = 0) -> np.ndarray:
    """(x, y) or (x, y, theta) as received over PoseStamped (same shape back)."""
    codec.stamp_to_time(stamp)
    p = np.asarray(pose, dtype=float).ravel()
    x, y, th = codec.pose_values(p)
    codec._finite("PoseStamped", "position", x, y)
    return np.array([x, y, _yaw(th)])[: p.size]


def roundtrip_obstacles(obstacles: np.ndarray, stamp: int = 0) -> np.ndarray:
    """(k, 5) obstacles as received over /obstacles: float32 states back as float64, checked."""
    codec.stamp_to_time(stamp)
    arr = np.asarray(obstacles, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 5:
        raise codec.MessageError(f"obstacles must be (k, 5), got shape {arr.shape}")
    out = arr.astype("<f4").astype(np.float64)
    if not np.isfinite(out).all():
        raise codec.MessageError("PointCloud2: non-finite obstacle state")
    return out
