"""Robot collisions with walls and dynamic obstacles.

Clearance to walls is exact for the grid geometry (distance from a point to the nearest
occupied cell square or the grid edge), looked up only near walls; far from walls the
distance field bounds it. A wall never lets the robot through: a motion that would make
the robot disc overlap an occupied cell is cut back (bisection) to the point of contact.
Obstacles ignore the robot and the robot may overlap them; only contact is recorded.

Counting rule (no double counting while grazing): a contact *starts* when the gap (edge
to edge distance) becomes <= 0 or the wall blocks a motion, and is counted once; it ends
only when the gap exceeds ``contact_release`` (0.05 m) again.
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def wall_clearance(dist, ox, oy, res, x, y, rmax):
    """Distance [m] from point (x, y) to the nearest occupied cell square or grid edge.

    Exact when the result is below ``rmax``; otherwise a value >= ``rmax``. 0 inside an
    occupied cell or outside the grid.
    """
    h, w = dist.shape
    fx = (x - ox) / res
    fy = (y - oy) / res
    ix = int(math.floor(fx))
    iy = int(math.floor(fy))
    if ix < 0 or iy < 0 or ix >= w or iy >= h:
        return 0.0
    d = dist[iy, ix]
    if d <= 0.0:
        return 0.0
    if d - res >= rmax:  # lower bound already clears rmax
        return d - res
    best = min(x - ox, ox + w * res - x, y - oy, oy + h * res - y)
    k = int(math.ceil(rmax / res)) + 1
    for jy in range(max(iy - k, 0), min(iy + k + 1, h)):
        cy0 = oy + jy * res
        ey = 0.0
        if y < cy0:
            ey = cy0 - y
        elif y > cy0 + res:
            ey = y - cy0 - res
        if ey >= best:
            continue
        for jx in range(max(ix - k, 0), min(ix + k + 1, w)):
            if dist[jy, jx] > 0.0:
                continue
            cx0 = ox + jx * res
            ex = 0.0
            if x < cx0:
                ex = cx0 - x
            elif x > cx0 + res:
                ex = x - cx0 - res
            e = math.sqrt(ex * ex + ey * ey)
            if e < best:
                best = e
    return best


@njit(cache=True)
def _cut_back(dist, ox, oy, res, x0, y0, x1, y1, need, c0, rmax):
    """Bisect the segment (x0, y0) -> (x1, y1), whose start clears ``need`` (clearance c0) and
    whose end does not, to the farthest point that still clears it: (x, y, clearance)."""
    lo = 0.0
    hi = 1.0
    c_lo = c0
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        cm = wall_clearance(dist, ox, oy, res, x0 + mid * (x1 - x0), y0 + mid * (y1 - y0), rmax)
        if cm >= need:
            lo = mid
            c_lo = cm
        else:
            hi = mid
    return x0 + lo * (x1 - x0), y0 + lo * (y1 - y0), c_lo


@njit(cache=True)
def block_motion(dist, ox, oy, res, x0, y0, x1, y1, radius, rmax):
    """Move the robot disc from (x0, y0) towards (x1, y1) without entering a wall.

    Returns (x, y, blocked, clearance at the end). The allowed clearance is ``radius``, or
    the clearance at the start when that is already smaller (the robot may move out, never
    further in). ``rmax`` (> radius) bounds the exact clearance search. A step longer than
    half the radius, from a free start, is checked at points half a radius apart, so that a
    wall thinner than the step cannot be jumped over (a small robot at a high speed).
    """
    c0 = -1.0
    n = int(math.ceil(math.hypot(x1 - x0, y1 - y0) / (0.5 * radius)))
    if n > 1:
        c0 = wall_clearance(dist, ox, oy, res, x0, y0, rmax)
        if c0 >= radius:
            xa, ya, ca = x0, y0, c0
            for k in range(1, n):
                xb = x0 + (k / n) * (x1 - x0)
                yb = y0 + (k / n) * (y1 - y0)
                cb = wall_clearance(dist, ox, oy, res, xb, yb, rmax)
                if cb < radius:
                    x, y, c = _cut_back(dist, ox, oy, res, xa, ya, xb, yb, radius, ca, rmax)
                    return x, y, True, c
                xa, ya, ca = xb, yb, cb
            x0, y0, c0 = xa, ya, ca  # the rest is one short piece
    c1 = wall_clearance(dist, ox, oy, res, x1, y1, rmax)
    if c1 >= radius:
        return x1, y1, False, c1
    if c0 < 0.0:
        c0 = wall_clearance(dist, ox, oy, res, x0, y0, rmax)
    need = min(radius, c0)
    if c1 >= c0:
        return x1, y1, False, c1
    x, y, c = _cut_back(dist, ox, oy, res, x0, y0, x1, y1, need, c0, rmax)
    return x, y, True, c


@njit(cache=True)
def contact_update(in_contact, gap, forced, release):
    """Hysteresis of one contact: returns (in_contact_now, started_now)."""
    if in_contact:
        if gap > release and not forced:
            return False, False
        return True, False
    if gap <= 0.0 or forced:
        return True, True
    return False, False
