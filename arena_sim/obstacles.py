"""Dynamic obstacles: circles moving at a constant speed, ignoring the robot.

Motions (``kind``):
- ``RANDOM`` (0): wander between random free points. A new target is drawn uniformly in a
  square of half-size ``wander_range`` around the obstacle and accepted only when the
  straight segment to it keeps the obstacle's radius clear of every wall (checked on the
  distance field), so an obstacle never passes through walls. After ``RANDOM_TRIES``
  rejected draws it walks back to where it came from (a segment known to be clear).
- ``YOYO`` (1) / ``LOOP`` (2): follow the waypoints, back and forth or round the loop.
An obstacle with a trigger waits until the robot comes within ``range`` of the trigger
point (or, with ``trigger_x = nan``, of the obstacle itself), then moves for good.

Randomness comes from a per-world buffer of uniform numbers drawn by the world's numpy
Generator (``refill``), so the compiled kernel needs no random state of its own and the
batched and single simulators consume the same numbers in the same order.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

NONE, RANDOM, YOYO, LOOP = -1, 0, 1, 2
MOTION_KINDS = {"random": RANDOM, "yoyo": YOYO, "loop": LOOP}
RANDOM_TRIES = 24
DRAWS_PER_TRY = 2
MAX_LEGS = 4


@njit(cache=True)
def segment_clear(dist, ox, oy, res, x0, y0, x1, y1, r):
    """True when a disc of radius ``r`` moving straight from (x0, y0) to (x1, y1) stays off walls.

    Points along the segment must read at least ``r + res`` on the distance field (the field
    under-estimates the true clearance by less than one cell); steps are at most res / 4,
    so between samples the clearance cannot dip below ``r - res / 25``.
    """
    h, w = dist.shape
    lx = x1 - x0
    ly = y1 - y0
    length = math.sqrt(lx * lx + ly * ly)
    need = r + res
    s = 0.0
    while True:
        if s > length:
            s = length
        px = x0 + (lx * s / length if length > 0.0 else 0.0)
        py = y0 + (ly * s / length if length > 0.0 else 0.0)
        ix = int(math.floor((px - ox) / res))
        iy = int(math.floor((py - oy) / res))
        if ix < 0 or iy < 0 or ix >= w or iy >= h:
            return False
        d = dist[iy, ix]
        if d < need:
            return False
        if s >= length:
            return True
        s += max(d - need, 0.25 * res)


@njit(cache=True)
def _retarget_random(k, obs, target, prev, dist, ox, oy, res, wander, rbuf, rpos):
    """Pick the next target of random-motion obstacle ``k``; returns the new buffer position."""
    x = obs[k, 0]
    y = obs[k, 1]
    r = obs[k, 4]
    h, w = dist.shape
    for _ in range(RANDOM_TRIES):
        u1 = rbuf[rpos]
        u2 = rbuf[rpos + 1]
        rpos += DRAWS_PER_TRY
        tx = x + (2.0 * u1 - 1.0) * wander
        ty = y + (2.0 * u2 - 1.0) * wander
        ix = int(math.floor((tx - ox) / res))
        iy = int(math.floor((ty - oy) / res))
        if ix < 0 or iy < 0 or ix >= w or iy >= h or dist[iy, ix] < r + res:
            continue
        if segment_clear(dist, ox, oy, res, x, y, tx, ty, r):
            prev[k, 0] = x
            prev[k, 1] = y
            target[k, 0] = tx
            target[k, 1] = ty
            return rpos
    # No clear segment found: go back along the segment we came by.
    target[k, 0] = prev[k, 0]
    target[k, 1] = prev[k, 1]
    prev[k, 0] = x
    prev[k, 1] = y
    return rpos


@njit(cache=True)
def _next_waypoint(k, kind, wp, nwp, wpi, wdir, target):
    m = nwp[k]
    if m <= 1:
        return
    if kind[k] == LOOP:
        wpi[k] = (wpi[k] + 1) % m
    else:
        if wpi[k] + wdir[k] < 0 or wpi[k] + wdir[k] >= m:
            wdir[k] = -wdir[k]
        wpi[k] += wdir[k]
    target[k, 0] = wp[k, wpi[k], 0]
    target[k, 1] = wp[k, wpi[k], 1]


@njit(cache=True)
def move_obstacles(n_obs, obs, speed, kind, target, prev, wp, nwp, wpi, wdir, active, trig,
                   robot_x, robot_y, dist, ox, oy, res, wander, dt, rbuf, rpos):
    """Advance the first ``n_obs`` obstacles of one world by ``dt`` seconds, in place.

    ``obs`` is (K, 5) [x, y, vx, vy, radius]; vx, vy receive the displacement / dt of this
    step. ``trig`` is (K, 3) [x, y, range] (range < 0: no trigger). Returns the new
    position in the random buffer ``rbuf``.
    """
    for k in range(n_obs):
        x0 = obs[k, 0]
        y0 = obs[k, 1]
        if not active[k]:
            tx = trig[k, 0]
            ty = trig[k, 1]
            if tx != tx:  # NaN: the obstacle's own position
                tx = x0
                ty = y0
            ddx = robot_x - tx
            ddy = robot_y - ty
            if ddx * ddx + ddy * ddy <= trig[k, 2] * trig[k, 2]:
                active[k] = True
        if active[k] and speed[k] > 0.0:
            remaining = speed[k] * dt
            # Up to MAX_LEGS legs per step keep the speed exact across waypoints.
            for _ in range(MAX_LEGS):
                ddx = target[k, 0] - obs[k, 0]
                ddy = target[k, 1] - obs[k, 1]
                d = math.sqrt(ddx * ddx + ddy * ddy)
                if d > remaining:
                    obs[k, 0] += ddx * remaining / d
                    obs[k, 1] += ddy * remaining / d
                    break
                obs[k, 0] = target[k, 0]
                obs[k, 1] = target[k, 1]
                remaining -= d
                if kind[k] == RANDOM:
                    rpos = _retarget_random(k, obs, target, prev, dist, ox, oy, res, wander, rbuf, rpos)
                else:
                    _next_waypoint(k, kind, wp, nwp, wpi, wdir, target)
                if remaining <= 0.0:
                    break
        obs[k, 2] = (obs[k, 0] - x0) / dt
        obs[k, 3] = (obs[k, 1] - y0) / dt
    return rpos


def draws_per_step(n_obs: int) -> int:
    """Upper bound of random numbers one world can consume in one step."""
    return n_obs * MAX_LEGS * RANDOM_TRIES * DRAWS_PER_TRY


def route_position(waypoints: np.ndarray, mode: str, s: float) -> tuple[np.ndarray, int, int]:
    """Point at arc length ``s`` [m] along a waypoint route, the index of the next waypoint
    and the direction (+1/-1) of travel. A yoyo route runs there and back."""
    wps = np.asarray(waypoints, dtype=float)
    m = len(wps)
    if m == 1:
        return wps[0].copy(), 0, 1
    if mode == "loop":
        legs = [(i, (i + 1) % m, 1) for i in range(m)]
    else:
        legs = [(i, i + 1, 1) for i in range(m - 1)] + [(i, i - 1, -1) for i in range(m - 1, 0, -1)]
    lengths = np.array([np.linalg.norm(wps[b] - wps[a]) for a, b, _ in legs])
    total = float(lengths.sum())
    if total <= 0.0:
        return wps[0].copy(), 0, 1
    s = s % total
    for (a, b, d), ln in zip(legs, lengths):
        if s <= ln and ln > 0.0:
            return wps[a] + (wps[b] - wps[a]) * (s / ln), b, d
        s -= ln
    a, b, d = legs[-1]
    return wps[b].copy(), b, d


def route_clear(world, route: np.ndarray, mode: str, r: float) -> bool:
    """True when a disc of radius ``r`` [m] following ``route`` (yoyo or loop) never touches a wall."""
    pts = np.ascontiguousarray(route, dtype=np.float64).reshape(-1, 2)
    return _route_clear(world.distance, float(world.origin[0]), float(world.origin[1]), float(world.resolution),
                        pts, mode == "loop", float(r))


@njit(cache=True)
def _route_clear(dist, ox, oy, res, pts, loop, r):
    # Every vertex reads at least r + res on the field (outside the grid: never), then every leg is
    # swept (segment_clear); a loop of three or more vertices also closes back to the first.
    h, w = dist.shape
    n = pts.shape[0]
    for k in range(n):
        ix = int(math.floor((pts[k, 0] - ox) / res))
        iy = int(math.floor((pts[k, 1] - oy) / res))
        if ix < 0 or iy < 0 or ix >= w or iy >= h or dist[iy, ix] < r + res:
            return False
    legs = n - 1 + (1 if loop and n > 2 else 0)
    for k in range(legs):
        j = (k + 1) % n
        if not segment_clear(dist, ox, oy, res, pts[k, 0], pts[k, 1], pts[j, 0], pts[j, 1], r):
            return False
    return True


def _random_phase(route, g, start_xy, robot_radius: float, clearance: float, rng) -> float:
    length = _route_length(route, g.mode)
    for _ in range(10):
        phase = float(rng.uniform())
        starts = [route_position(route, g.mode, (j / g.count + phase) % 1.0 * length)[0] for j in range(g.count)]
        if all(np.hypot(*(p - start_xy)) >= robot_radius + g.radius[1] + clearance for p in starts):
            break
    return phase


def spawn(world, scenario, start_xy, robot_radius: float, rng: np.random.Generator,
          start_clearance: float = 1.0) -> dict:
    """Initial state of every obstacle of ``scenario`` for one episode.

    Random-motion obstacles start at free cells of the largest component of their free
    space, at least ``start_clearance`` [m] (edge to edge) from the robot start and, where
    possible, apart from each other. Waypoint obstacles start spread along their route from
    the group's ``phase``, shifted by a random offset within ``jitter`` that keeps the route
    clear of walls.
    Returns arrays with one row per obstacle: obs (k, 5), speed, kind, target, prev,
    waypoints (k, M, 2), nwp, wpi, wdir, active, trig (k, 3).
    """
    from arena_sim.episodes import largest_component_cells  # cached per world

    start_xy = np.asarray(start_xy, dtype=float)[:2]
    rows = []
    placed: list[tuple[float, float, float]] = []
    for g in scenario.obstacles:
        if g.motion == "waypoints":
            base = np.asarray(g.waypoints, dtype=float)
            # A random phase is drawn only when asked, so other scenarios keep their random streams;
            # it is drawn again (up to 10 times) while an obstacle would start at the robot.
            phase = float(g.phase) if g.phase != "random" else _random_phase(base, g, start_xy, robot_radius,
                                                                           start_clearance, rng)
        for j in range(g.count):
            r = float(rng.uniform(g.radius[0], g.radius[1]))
            row = {"r": r, "speed": g.speed, "wp": np.zeros((1, 2)), "nwp": 0, "wpi": 0, "wdir": 1}
            if g.motion == "random":
                comp = largest_component_cells(world, g.radius[1])
                best = None
                for _ in range(50):
                    p = world.sample_cells(rng, comp)[0]
                    if np.hypot(*(p - start_xy)) < robot_radius + r + start_clearance:
                        continue
                    best = p
                    if all(np.hypot(p[0] - qx, p[1] - qy) > r + qr + 0.1 for qx, qy, qr in placed):
                        break
                if best is None:
                    best = world.sample_cells(rng, comp)[0]
                row.update(pos=best, kind=RANDOM, target=best.copy(), prev=best.copy())
            else:
                route = base
                if g.jitter > 0.0:
                    for _ in range(10):
                        cand = base + rng.uniform(-g.jitter, g.jitter, size=2)
                        if route_clear(world, cand, g.mode, r):
                            route = cand
                            break
                pos, nxt, d = route_position(route, g.mode, (j / g.count + phase) % 1.0 * _route_length(route, g.mode))
                row.update(pos=pos, kind=MOTION_KINDS[g.mode], target=route[nxt].copy(), prev=pos.copy(),
                           wp=route, nwp=len(route), wpi=nxt, wdir=d)
            if g.trigger is None:
                row.update(active=True, trig=(np.nan, np.nan, -1.0))
            else:
                tp = g.trigger.position
                xy = (np.nan, np.nan) if tp == "obstacle" else tuple(start_xy) if tp == "robot_start" else tp
                row.update(active=False, trig=(xy[0], xy[1], g.trigger.range))
            placed.append((float(row["pos"][0]), float(row["pos"][1]), r))
            rows.append(row)
    k = len(rows)
    m = max([len(rw["wp"]) for rw in rows] + [1])
    out = {
        "obs": np.zeros((k, 5)), "speed": np.zeros(k), "kind": np.full(k, NONE, dtype=np.int64),
        "target": np.zeros((k, 2)), "prev": np.zeros((k, 2)), "wp": np.zeros((k, m, 2)),
        "nwp": np.zeros(k, dtype=np.int64), "wpi": np.zeros(k, dtype=np.int64), "wdir": np.ones(k, dtype=np.int64),
        "active": np.zeros(k, dtype=bool), "trig": np.zeros((k, 3)),
    }
    for i, rw in enumerate(rows):
        out["obs"][i, :2] = rw["pos"]
        out["obs"][i, 4] = rw["r"]
        out["speed"][i] = rw["speed"]
        out["kind"][i] = rw["kind"]
        out["target"][i] = rw["target"]
        out["prev"][i] = rw["prev"]
        out["wp"][i, :len(rw["wp"])] = rw["wp"]
        out["nwp"][i] = rw["nwp"]
        out["wpi"][i] = rw["wpi"]
        out["wdir"][i] = rw["wdir"]
        out["active"][i] = rw["active"]
        out["trig"][i] = rw["trig"]
    return out


def _route_length(route: np.ndarray, mode: str) -> float:
    seg = np.linalg.norm(np.diff(route, axis=0), axis=1).sum() if len(route) > 1 else 0.0
    if mode == "loop" and len(route) > 2:
        return float(seg + np.linalg.norm(route[-1] - route[0]))
    return float(2.0 * seg)
