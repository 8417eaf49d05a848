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
per step for all worlds. The scan reduction is one compiled pass (numba) over the batch: it runs
every step of training, where the numpy form (clip, then ``minimum.reduceat``) took 3x as long (146 vs 44 us for 64 scans).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from arena_sim.errors import ConfigError


def bin_starts(beams: int, size: int) -> np.ndarray:
    """First beam index of each of ``size`` nearly equal bins over ``beams`` beams."""
    if not (isinstance(size, (int, np.integer)) and 1 <= size <= beams):
        raise ConfigError(f"scan_size = {size!r} must be an integer in [1, {beams}] (the lidar's beam count)")
    return (np.arange(size, dtype=np.int64) * beams) // size


def downsample_scan(scan: np.ndarray, size: int, range_max: float) -> np.ndarray:
    """(..., beams) ranges -> (..., size) float32, min over each bin, inf/NaN -> range_max."""
    scan = np.asarray(scan, dtype=np.float32)
    beams = scan.shape[-1]
    starts = bin_starts(beams, size)
    flat = np.ascontiguousarray(scan.reshape(-1, beams))
    out = np.empty((flat.shape[0], size), dtype=np.float32)
    _bin_min(flat, starts, np.float32(range_max), out)
    return out.reshape(scan.shape[:-1] + (size,))


@njit(cache=True)
def _bin_min(scan, starts, range_max, out):
    """out[k, b] = min over bin b of scan[k] with NaN/+inf/> range_max read as range_max."""
    n, beams = scan.shape
    size = starts.shape[0]
    for k in range(n):
        for b in range(size):
            hi = starts[b + 1] if b + 1 < size else beams
            m = range_max
            for j in range(starts[b], hi):
                v = scan[k, j]
                if v < m:  # False for NaN: NaN counts as range_max
                    m = v
            out[k, b] = m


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
