"""The DRL agent's observation, shared by the training environment and the deployed planner.

``[downsampled scan (S values, m), subgoal distance (m), subgoal angle (rad)]``:
- the 360-beam scan is reduced to S bins by taking the minimum over each bin (the paper uses
  S = 344; S = beams keeps the full scan); ``+inf`` (no return, REP-117) and NaN become
  ``range_max``;
- the subgoal is given in polar coordinates in the robot frame (x forward, angle counter-clockwise
  positive, wrapped to [-pi, pi)).
The action is normalised to [-1, 1]^2 in the policy and scaled here, at the boundary, to the
robot's limits (``action_to_command``): v in [0, v_max], w in [-w_max, w_max].
Every function works on a batch (leading dimensions) so the vectorised environment calls it once
per step for all worlds.
"""
from __future__ import annotations

import numpy as np

from arena_sim.errors import ConfigError


def bin_starts(beams: int, size: int) -> np.ndarray:
    """First beam index of each of ``size`` nearly equal bins over ``beams`` beams."""
    if not (isinstance(size, (int, np.integer)) and 1 <= size <= beams):
        raise ConfigError(f"scan_size = {size!r} must be an integer in [1, {beams}] (the lidar's beam count)")
    return (np.arange(size, dtype=np.int64) * beams) // size


def downsample_scan(scan: np.ndarray, size: int, range_max: float) -> np.ndarray:
    """(..., beams) ranges -> (..., size) float32, min over each bin, inf/NaN -> range_max."""
    scan = np.asarray(scan, dtype=np.float32)
    clipped = np.minimum(np.nan_to_num(scan, nan=range_max, posinf=range_max), np.float32(range_max))
    if size == scan.shape[-1]:
        return clipped
    return np.minimum.reduceat(clipped, bin_starts(scan.shape[-1], size), axis=-1)


def subgoal_polar(pose: np.ndarray, subgoal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) and angle (rad, robot frame, in [-pi, pi)) of ``subgoal`` (..., 2) from ``pose`` (..., 3)."""
    pose = np.asarray(pose, dtype=np.float64)
    d = np.asarray(subgoal, dtype=np.float64) - pose[..., :2]
    dist = np.hypot(d[..., 0], d[..., 1])
    ang = np.arctan2(d[..., 1], d[..., 0]) - pose[..., 2]
    return dist, (ang + np.pi) % (2.0 * np.pi) - np.pi


def observation_vector(scan: np.ndarray, pose: np.ndarray, subgoal: np.ndarray, size: int,
                       range_max: float) -> np.ndarray:
    """The agent's input, (..., size + 2) float32."""
    dist, ang = subgoal_polar(pose, subgoal)
    ds = downsample_scan(scan, size, range_max)
    return np.concatenate([ds, dist[..., None].astype(np.float32), ang[..., None].astype(np.float32)], axis=-1)


def action_to_command(action: np.ndarray, v_max: float, w_max: float) -> np.ndarray:
    """(..., 2) normalised actions (clipped to [-1, 1]) -> (..., 2) commands (v [m/s], w [rad/s])."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return np.stack([(a[..., 0] + 1.0) * 0.5 * v_max, a[..., 1] * w_max], axis=-1)
