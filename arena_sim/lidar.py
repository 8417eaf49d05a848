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

    ``dist`` is an (H, W) distance field whose occupied cells hold 0. Returns ``inf`` when
    nothing is hit within ``tmax``.
    """
    h, w = dist.shape
    t = 0.0
    while t <= tmax:
        fx = (px + t * dx - ox) / res
        fy = (py + t * dy - oy) / res
        ix = int(math.floor(fx))
        iy = int(math.floor(fy))
        if ix < 0 or iy < 0 or ix >= w or iy >= h:
            return t
        d = dist[iy, ix]
        if d > 2.0 * res:
            # The field at a cell centre under-estimates the distance from any point of the
            # cell to the nearest occupied cell by less than one cell, so this step is safe.
            t += d - res
            continue
        # Exact traversal cell by cell from the current point.
        sx = 1 if dx > 0.0 else -1
        sy = 1 if dy > 0.0 else -1
        if dx != 0.0:
            bx = (ix + (1 if dx > 0.0 else 0)) * res + ox
            tmx = (bx - px) / dx
            tdx = res / abs(dx)
        else:
            tmx = math.inf
            tdx = math.inf
        if dy != 0.0:
            by = (iy + (1 if dy > 0.0 else 0)) * res + oy
            tmy = (by - py) / dy
            tdy = res / abs(dy)
        else:
            tmy = math.inf
            tdy = math.inf
        t_enter = t
        resume = False
        while True:
            if t_enter > tmax:
                return math.inf
            if ix < 0 or iy < 0 or ix >= w or iy >= h:
                return t_enter
            d = dist[iy, ix]
            if d <= 0.0:
                return t_enter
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
            # resume in has d > 2 res and sphere tracing makes progress.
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


@njit(cache=True)
def scan_into(out, dist, ox, oy, res, px, py, th, range_max, obs, n_obs, near):
    """Fill ``out`` (beams,) float32 with ranges from pose (px, py, th).

    ``obs`` is (K, 5) [x, y, vx, vy, radius] of which the first ``n_obs`` rows are live;
    ``near`` is an int64 scratch array of length >= K.
    """
    beams = out.shape[0]
    inc = 2.0 * math.pi / beams
    # Cull obstacles that no beam can reach.
    m = 0
    for k in range(n_obs):
        ddx = obs[k, 0] - px
        ddy = obs[k, 1] - py
        lim = range_max + obs[k, 4]
        if ddx * ddx + ddy * ddy <= lim * lim:
            near[m] = k
            m += 1
    for i in range(beams):
        a = th + (-math.pi + i * inc)
        dx = math.cos(a)
        dy = math.sin(a)
        t = ray_wall(dist, ox, oy, res, px, py, dx, dy, range_max)
        for j in range(m):
            k = near[j]
            tc = ray_circle(px, py, dx, dy, obs[k, 0], obs[k, 1], obs[k, 4])
            if tc < t:
                t = tc
        out[i] = np.float32(t) if t <= range_max else np.float32(np.inf)


def scan(world, pose, beams: int = 360, range_max: float = 3.5, obstacles: np.ndarray | None = None) -> np.ndarray:
    """One scan of ``world`` from ``pose`` (x, y, theta) with optional (k, 5) obstacles; float32 (beams,)."""
    obs = np.zeros((0, 5)) if obstacles is None else np.ascontiguousarray(obstacles, dtype=np.float64).reshape(-1, 5)
    out = np.empty(beams, dtype=np.float32)
    scan_into(out, world.distance, float(world.origin[0]), float(world.origin[1]), float(world.resolution),
              float(pose[0]), float(pose[1]), float(pose[2]), float(range_max), obs, obs.shape[0],
              np.empty(max(obs.shape[0], 1), dtype=np.int64))
    return out
