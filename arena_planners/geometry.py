"""Plane geometry the local planners share (robot frame: x forward, y left; metres).

Polylines (the local plan): ``project_on_polyline`` (distance and arc length of the nearest
foot), ``resample_polyline``; frames: ``to_robot_frame``, ``scan_points_robot`` (the finite
scan hits in the robot frame).
"""
from __future__ import annotations

import numpy as np

from arena_sim.types import Observation


def project_on_polyline(p: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance [m] of points p (S, 2) to the polyline ``line`` (N, 2), and the arc length [m]
    along the polyline of each point's nearest foot."""
    if len(line) == 1:
        return np.linalg.norm(p - line[0], axis=1), np.zeros(len(p))
    a, e = line[:-1], np.diff(line, axis=0)
    ee = np.maximum((e * e).sum(1), 1e-12)
    s = np.clip(((p[:, None, :] - a[None]) * e[None]).sum(2) / ee[None], 0.0, 1.0)
    foot = a[None] + s[..., None] * e[None]
    d2 = ((p[:, None, :] - foot) ** 2).sum(2)
    seg = np.argmin(d2, axis=1)
    rows = np.arange(len(p))
    start = np.concatenate([[0.0], np.cumsum(np.sqrt(ee))])[:-1]
    return np.sqrt(d2[rows, seg]), start[seg] + s[rows, seg] * np.sqrt(ee[seg])


def resample_polyline(line: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` metres along ``line`` (N, 2), both ends kept."""
    line = np.asarray(line, float).reshape(-1, 2)
    if len(line) < 2:
        return line
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    if s[-1] <= spacing:
        return line[[0, -1]]
    q = np.linspace(0.0, s[-1], int(np.ceil(s[-1] / spacing)) + 1)
    return np.stack([np.interp(q, s, line[:, 0]), np.interp(q, s, line[:, 1])], axis=1)


def to_robot_frame(xy: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Map-frame points (..., 2) -> robot frame (x forward, y left)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = np.asarray(xy, float) - pose[:2]
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def scan_points_robot(obs: Observation) -> np.ndarray:
    """Finite scan hits in the robot frame (M, 2)."""
    r = obs.scan.astype(np.float64)
    ang = obs.angle_min + obs.angle_increment * np.arange(r.size)
    ok = np.isfinite(r) & (r <= obs.range_max) & (r >= obs.range_min)
    return np.stack([r[ok] * np.cos(ang[ok]), r[ok] * np.sin(ang[ok])], axis=1)
