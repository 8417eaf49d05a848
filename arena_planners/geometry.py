"""Plane geometry the local planners share (robot frame: x forward, y left; metres).

Polylines (the local plan): ``project_on_polyline`` (distance and arc length of the nearest
foot), ``resample_polyline``; frames: ``to_robot_frame``, ``scan_points_robot`` (the finite
scan hits in the robot frame).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from arena_sim.types import Observation


@njit(cache=True)
def project_on_polyline(p: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance [m] of points p (S, 2) to the polyline ``line`` (N, 2), and the arc length [m]
    along the polyline of each point's nearest foot (the first segment's, on a tie).

    Compiled: DWA projects 2 x 144 points per call, and numpy's (S, N) temporaries cost more than
    the arithmetic."""
    n_pts, n_line = p.shape[0], line.shape[0]
    dist, along = np.empty(n_pts), np.zeros(n_pts)
    if n_line == 1:
        for i in range(n_pts):
            dx, dy = p[i, 0] - line[0, 0], p[i, 1] - line[0, 1]
            dist[i] = math.sqrt(dx * dx + dy * dy)
        return dist, along
    ee, start = np.empty(n_line - 1), np.empty(n_line - 1)
    total = 0.0
    for k in range(n_line - 1):
        ex, ey = line[k + 1, 0] - line[k, 0], line[k + 1, 1] - line[k, 1]
        ee[k] = max(ex * ex + ey * ey, 1e-12)
        start[k] = total
        total += math.sqrt(ee[k])
    for i in range(n_pts):
        best, seg, frac = np.inf, 0, 0.0
        for k in range(n_line - 1):
            ax, ay = line[k, 0], line[k, 1]
            ex, ey = line[k + 1, 0] - ax, line[k + 1, 1] - ay
            s = min(max(((p[i, 0] - ax) * ex + (p[i, 1] - ay) * ey) / ee[k], 0.0), 1.0)
            fx, fy = p[i, 0] - (ax + s * ex), p[i, 1] - (ay + s * ey)
            d2 = fx * fx + fy * fy
            if d2 < best:
                best, seg, frac = d2, k, s
        dist[i], along[i] = math.sqrt(best), start[seg] + frac * math.sqrt(ee[seg])
    return dist, along


def resample_polyline(line: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` metres along ``line`` (N, 2), both ends kept.

    Compiled; bit for bit the numpy formulation it replaced (np.linspace of the arc lengths,
    np.interp of each coordinate; test_local_dwa_compiled compares them)."""
    line = np.asarray(line, float).reshape(-1, 2)
    if len(line) < 2:
        return line
    return _resample(line, float(spacing))


@njit(cache=True)
def linspace(lo: float, hi: float, n: int) -> np.ndarray:
    """np.linspace(lo, hi, n) for n >= 2, bit for bit: ``i * step + lo``, the last sample ``hi``."""
    out = np.empty(n)
    step = (hi - lo) / (n - 1)
    for i in range(n):
        out[i] = i * step + lo
    out[n - 1] = hi
    return out


@njit(cache=True)
def _interp(q: np.ndarray, s: np.ndarray, f: np.ndarray) -> np.ndarray:
    """np.interp(q, s, f) for sorted q within [s[0], s[-1]] and non-decreasing s."""
    out = np.empty(q.shape[0])
    last = s.shape[0] - 1
    j = 0
    for i in range(q.shape[0]):
        x = q[i]
        while j < last and s[j + 1] <= x:  # the last knot at or below x (numpy's binary search)
            j += 1
        while j > 0 and s[j] > x:
            j -= 1
        if j == last or s[j] == x:
            out[i] = f[j]
            continue
        slope = (f[j + 1] - f[j]) / (s[j + 1] - s[j])
        res = slope * (x - s[j]) + f[j]
        if res != res:  # numpy: if nan, try from the other end
            res = slope * (x - s[j + 1]) + f[j + 1]
            if res != res and f[j] == f[j + 1]:
                res = f[j]
        out[i] = res
    return out


@njit(cache=True)
def _resample(line: np.ndarray, spacing: float) -> np.ndarray:
    """``resample_polyline`` for a (N, 2) float64 line of N >= 2 points."""
    n = line.shape[0]
    seg = segment_lengths(line)
    s = np.empty(n)
    s[0] = 0.0
    for k in range(n - 1):  # np.cumsum: in order
        s[k + 1] = s[k] + seg[k]
    if s[n - 1] <= spacing:
        out = np.empty((2, 2))
        out[0], out[1] = line[0], line[n - 1]
        return out
    q = linspace(0.0, s[n - 1], int(np.ceil(s[n - 1] / spacing)) + 1)
    xs, ys = _interp(q, s, np.ascontiguousarray(line[:, 0])), _interp(q, s, np.ascontiguousarray(line[:, 1]))
    out = np.empty((q.shape[0], 2))
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1] = xs[i], ys[i]
    return out


def to_robot_frame(xy: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Map-frame points (..., 2) -> robot frame (x forward, y left)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = np.asarray(xy, float) - pose[:2]
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def scan_points_robot(obs: Observation) -> np.ndarray:
    """Finite scan hits within the range limits, in the robot frame (M, 2).

    Compiled; bit for bit the numpy formulation it replaced (arena_planners/dwa_numpy.py)."""
    return _scan_points(obs.scan, obs.angle_min, obs.angle_increment, obs.range_min, obs.range_max)


@njit(cache=True)
def _scan_points(scan: np.ndarray, angle_min: float, angle_increment: float, range_min: float,
                 range_max: float) -> np.ndarray:
    out = np.empty((scan.shape[0], 2))
    m = 0
    for i in range(scan.shape[0]):
        r = np.float64(scan[i])
        if math.isfinite(r) and r <= range_max and r >= range_min:
            a = angle_min + angle_increment * i
            out[m, 0], out[m, 1] = r * math.cos(a), r * math.sin(a)
            m += 1
    return out[:m]


@njit(cache=True)
def segment_lengths(line: np.ndarray) -> np.ndarray:
    """np.linalg.norm(np.diff(line, axis=0), axis=1) for a (N, 2) line, bit for bit."""
    seg = np.empty(max(line.shape[0] - 1, 0))
    for k in range(seg.shape[0]):
        dx, dy = line[k + 1, 0] - line[k, 0], line[k + 1, 1] - line[k, 1]
        seg[k] = math.sqrt(dx * dx + dy * dy)
    return seg


@njit(cache=True, inline="always")
def cell_key(x: float, y: float, cell: float) -> int:
    """One integer per ``cell``-sized square (DWA thins scan hits by it, MPC clusters them)."""
    return np.int64(np.floor(x / cell)) * 1_000_003 + np.int64(np.floor(y / cell))
