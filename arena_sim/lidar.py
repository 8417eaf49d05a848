"""2-D lidar: rays against the occupancy grid and against circular obstacles.

Walls: sphere tracing on the world's distance field (``World.distance``, metres from each
cell centre to the nearest occupied cell) with a conservative step, switching to an exact
grid traversal (Amanatides-Woo) when close to a wall, so a hit lies exactly on the
boundary of the first occupied cell the ray enters. Outside the grid counts as occupied.
Obstacles: exact ray-circle intersection. Ranges are measured from the robot centre,
computed in float64 and returned as float32; ``+inf`` where nothing lies within
``range_max`` (REP-117). Beam i points at ``theta + angle_min + i * angle_increment``
with ``angle_min = -pi`` and ``angle_increment = 2 pi / beams``.

Compiled with numba (``cache=True``) and without fast-math, so the batched and the single
simulator produce the same bits.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

ANGLE_MIN = -math.pi


def angle_increment(beams: int) -> float:
    return 2.0 * math.pi / beams


@njit(cache=True)
def ray_wall(dist, ox, oy, res, px, py, dx, dy, tmax):
    """Distance [m] along unit direction (dx, dy) from (px, py) to the first occupied cell.

    ``dist`` is an (H, W) distance field [m] whose occupied cells hold 0. Returns ``inf``
    when nothing is hit within ``tmax``. Works in grid units (cells) internally.
    """
    h, w = dist.shape
    inv = 1.0 / res
    gx = (px - ox) * inv
    gy = (py - oy) * inv
    tmax_c = tmax * inv
    t = 0.0  # cells along the ray
    while t <= tmax_c:
        fx = gx + t * dx
        fy = gy + t * dy
        if fx < 0.0 or fy < 0.0 or fx >= w or fy >= h:
            return t * res
        ix = int(fx)
        iy = int(fy)
        d = dist[iy, ix] * inv
        if d > 2.0:
            # The field at a cell centre under-estimates the distance from any point of the
            # cell to the nearest occupied cell by less than one cell, so this step is safe.
            t += d - 1.0
            continue
        # Exact traversal cell by cell (Amanatides-Woo) from the current point.
        sx = 1 if dx > 0.0 else -1
        sy = 1 if dy > 0.0 else -1
        if dx != 0.0:
            idx = 1.0 / dx
            tmx = ((ix + (1 if dx > 0.0 else 0)) - gx) * idx
            tdx = abs(idx)
        else:
            tmx = math.inf
            tdx = math.inf
        if dy != 0.0:
            idy = 1.0 / dy
            tmy = ((iy + (1 if dy > 0.0 else 0)) - gy) * idy
            tdy = abs(idy)
        else:
            tmy = math.inf
            tdy = math.inf
        t_enter = t
        resume = False
        while True:
            if t_enter > tmax_c:
                return math.inf
            if ix < 0 or iy < 0 or ix >= w or iy >= h:
                return t_enter * res
            d = dist[iy, ix]
            if d <= 0.0:
                return t_enter * res
            if d > 3.0 * res:
                resume = True
                break
            if tmx < tmy:
                t_enter = tmx
                tmx += tdx
                ix += sx
            else:
                t_enter = tmy
                tmy += tdy
                iy += sy
        if resume:
            # Neighbouring cells differ by at most one cell in the field, so the cell we
            # resume in has d > 2 cells and sphere tracing makes progress.
            t = t_enter + 1e-12
    return math.inf


@njit(cache=True)
def ray_circle(px, py, dx, dy, cx, cy, r):
    """Smallest t >= 0 where the ray meets the circle; 0 when starting inside; inf if missed."""
    fx = px - cx
    fy = py - cy
    b = fx * dx + fy * dy
    c = fx * fx + fy * fy - r * r
    disc = b * b - c
    if disc < 0.0:
        return math.inf
    sq = math.sqrt(disc)
    t1 = -b + sq
    if t1 < 0.0:
        return math.inf
    t0 = -b - sq
    return t0 if t0 > 0.0 else 0.0


def beam_table(beams: int) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of the beam angles in the robot frame, (beams,) each."""
    a = ANGLE_MIN + angle_increment(beams) * np.arange(beams)
    return np.cos(a), np.sin(a)


@njit(cache=True)
def scan_into(out, dist, ox, oy, res, px, py, th, range_max, obs, n_obs, ca, sa, tbuf):
    """Fill ``out`` (beams,) float32 with ranges from pose (px, py, th).

    ``obs`` is (K, 5) [x, y, vx, vy, radius] of which the first ``n_obs`` rows are live;
    ``ca``, ``sa`` come from ``beam_table``; ``tbuf`` is a float64 scratch of length beams.
    """
    beams = out.shape[0]
    inc = 2.0 * math.pi / beams
    c = math.cos(th)
    s = math.sin(th)
    for i in range(beams):
        dx = c * ca[i] - s * sa[i]
        dy = s * ca[i] + c * sa[i]
        tbuf[i] = ray_wall(dist, ox, oy, res, px, py, dx, dy, range_max)
    # Each obstacle is tested only against the beams within its angular extent (+1 beam).
    for k in range(n_obs):
        ddx = obs[k, 0] - px
        ddy = obs[k, 1] - py
        r = obs[k, 4]
        dd = math.sqrt(ddx * ddx + ddy * ddy)
        if dd - r > range_max:
            continue
        if dd <= r:
            lo = 0
            hi = beams - 1
        else:
            half = math.asin(r / dd)
            centre = math.atan2(ddy, ddx) - th - ANGLE_MIN
            lo = int(math.floor((centre - half) / inc)) - 1
            hi = int(math.ceil((centre + half) / inc)) + 1
            if hi - lo >= beams:
                lo = 0
                hi = beams - 1
        for j in range(lo, hi + 1):
            i = j % beams
            dx = c * ca[i] - s * sa[i]
            dy = s * ca[i] + c * sa[i]
            tc = ray_circle(px, py, dx, dy, obs[k, 0], obs[k, 1], r)
            if tc < tbuf[i]:
                tbuf[i] = tc
    for i in range(beams):
        out[i] = np.float32(tbuf[i]) if tbuf[i] <= range_max else np.float32(np.inf)


def scan(world, pose, beams: int = 360, range_max: float = 3.5, obstacles: np.ndarray | None = None) -> np.ndarray:
    """One scan of ``world`` from ``pose`` (x, y, theta) with optional (k, 5) obstacles; float32 (beams,)."""
    obs = np.zeros((0, 5)) if obstacles is None else np.ascontiguousarray(obstacles, dtype=np.float64).reshape(-1, 5)
    out = np.empty(beams, dtype=np.float32)
    ca, sa = beam_table(beams)
    scan_into(out, world.distance, float(world.origin[0]), float(world.origin[1]), float(world.resolution),
              float(pose[0]), float(pose[1]), float(pose[2]), float(range_max), obs, obs.shape[0],
              ca, sa, np.empty(beams))
    return out
