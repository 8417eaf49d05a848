"""A* global planner on the inflated occupancy grid (the paper's global planner).

The grid is ``World.occupied`` inflated by robot radius + ``inflation_margin``: a cell is
blocked when its centre lies closer than that to an obstacle (``World.inflated``). The hits
of the current scan are marked into a copy of that grid and inflated the same way (an
obstacle layer, as Nav2's costmaps have), so a replan routes around what blocks the robot.

Search: 8-connected, true octile step costs (1 and sqrt 2 cells) and the octile heuristic,
so the result is a shortest path of that graph. A diagonal step needs both orthogonal
neighbours free (no corner cutting), so no step touches a blocked cell, not even at a corner.
By default A* runs over jump points (Harabor & Grastien, the variant without corner
cutting): it expands only cells where an optimal path may turn, so it returns the same
optimal cost as plain A* (``jump_points: false``) with far fewer heap operations.
Optional shortcut smoothing replaces runs of vertices by straight segments that a
conservative grid traversal proves free of blocked cells.

Coordinates: metres in the ``map`` frame outside, continuous cell units inside
(``(xy - origin) / resolution``; cell (ix, iy) spans [ix, ix + 1) x [iy, iy + 1)).
Kernels are numba ``njit(cache=True)`` without fastmath, so results are bit-reproducible.
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from pathlib import Path

import numba as nb
import numpy as np

from arena_sim.errors import PlanningError
from arena_sim.params import PARAMS_DIR, load_params, param
from arena_sim.types import RobotParams
from arena_sim.world import World

PARAMS_FILE = PARAMS_DIR / "global_planner.yaml"
PARAMS_NODE = "global_planner"

# Heap keys pack (f, h) into one int64: f rounded to 2**-16 cells in the high bits, h (the
# tie-break: prefer the node nearer the goal) rounded to 1/16 cell in the low 20 bits. On
# open grids thousands of nodes share one exact f; only an exact tie lets the h tie-break
# keep the search narrow, and float noise in f would hide those ties. The rounding can make
# a returned path longer than the optimum by about 2**-16 cells per step in the worst case
# (in practice 0). Limits: f < 2**27 cells, h tie-break saturates at 65536 cells.
_F_SCALE = 65536.0
_H_SCALE = 16.0
_H_BITS = 20
_H_MAX = (1 << _H_BITS) - 1


@dataclass(frozen=True)
class AStarParams:
    """Global-planner parameters (params/global_planner.yaml, node ``global_planner``)."""

    inflation_margin: float = param(0.15, 0.0, 5.0, help="extra inflation beyond the robot radius [m]")
    smoothing: bool = param(True, help="shortcut the grid path by straight segments that stay out of the inflation")
    obstacle_layer: bool = param(True, help="mark the current scan's hits into the grid before planning")
    snap_distance: float = param(1.0, 0.0, 20.0,
                                 help="farthest a start (or goal) inside the inflation is moved to free space [m]")
    snap_goal: bool = param(True, help="snap a goal inside the inflation to the nearest free cell (else error)")
    jump_points: bool = param(True, help="search over jump points (Harabor & Grastien): the same optimal cost as "
                                         "plain A*, far fewer heap operations")

    @classmethod
    def load(cls, path: str | Path = PARAMS_FILE, overrides: dict | None = None) -> "AStarParams":
        return load_params(cls, path, PARAMS_NODE, overrides)


# --- numba kernels (continuous cell coordinates, blocked[iy, ix] uint8) ----------------

@nb.njit(cache=True, error_model='numpy')
def _heap_grow(keys, vals, size):
    """Double the heap's capacity; returns (keys, vals, new capacity)."""
    cap = 2 * keys.size
    keys2 = np.empty(cap, np.int64)
    vals2 = np.empty(cap, np.int32)
    keys2[:size] = keys[:size]
    vals2[:size] = vals[:size]
    return keys2, vals2, cap


@nb.njit(cache=True, error_model='numpy')
def _heap_push(keys, vals, size, key, v):
    """4-ary min-heap insert (sift up with a hole); returns the new size. Four children per
    node halve the depth of a binary heap, which pays in pops, the A* hot spot. Against numba's
    heapq in the same search (``bench/astar_heap.py``): 1.22-1.26x faster on a 1000 x 1000
    grid, equal on office (0.92-1.02x, within the noise)."""
    i = size
    while i > 0:
        p = (i - 1) >> 2
        if keys[p] <= key:
            break
        keys[i] = keys[p]
        vals[i] = vals[p]
        i = p
    keys[i] = key
    vals[i] = v
    return size + 1


@nb.njit(cache=True, error_model='numpy')
def _heap_pop(keys, vals, size):
    """Remove the root (read ``vals[0]`` before); returns the new size."""
    size -= 1
    key = keys[size]
    v = vals[size]
    i = 0
    while True:
        c = 4 * i + 1
        if c >= size:
            break
        m = c
        mk = keys[c]
        for j in range(c + 1, min(c + 4, size)):
            if keys[j] < mk:
                mk = keys[j]
                m = j
        if key <= mk:
            break
        keys[i] = mk
        vals[i] = vals[m]
        i = m
    keys[i] = key
    vals[i] = v
    return size


@nb.njit(cache=True, error_model='numpy')
def _octile(dx, dy):
    ax = abs(dx)
    ay = abs(dy)
    return (max(ax, ay) - min(ax, ay)) + 1.4142135623730951 * min(ax, ay)


@nb.njit(cache=True, error_model='numpy')
def _key(f, h):
    hq = int(h * _H_SCALE + 0.5)
    if hq > _H_MAX:
        hq = _H_MAX
    return (np.int64(f * _F_SCALE + 0.5) << _H_BITS) | hq


@nb.njit(cache=True, error_model='numpy')
def _padded(blocked):
    """Cell states with a one-cell blocked border (no bounds checks in the inner loops):
    0 blocked, 1 free, 2 closed (a free cell A* has expanded). Returns (states, padded width)."""
    h_, w_ = blocked.shape
    pw = w_ + 2
    free = np.zeros((h_ + 2) * pw, np.uint8)
    for iy in range(h_):
        row = (iy + 1) * pw + 1
        for ix in range(w_):
            free[row + ix] = blocked[iy, ix] == 0
    return free, pw


@nb.njit(cache=True, error_model='numpy')
def _unpack_path(parent, start, goal, pw, w_):
    """Flat unpadded cell indices start..goal from the parent links; links longer than one
    step (jump points) are filled with the straight or diagonal cells between them."""
    count = 1
    c = goal
    while c != start:
        p = parent[c]
        cy, py = c // pw, p // pw
        count += max(abs(c - cy * pw - (p - py * pw)), abs(cy - py))
        c = p
    out = np.empty(count, np.int64)
    i = count - 1
    c = goal
    while True:
        cy = c // pw
        cx = c - cy * pw
        out[i] = (cy - 1) * w_ + (cx - 1)
        if c == start:
            break
        p = parent[c]
        py = p // pw
        px = p - py * pw
        sx = 1 if px > cx else (-1 if px < cx else 0)
        sy = 1 if py > cy else (-1 if py < cy else 0)
        for _ in range(max(abs(px - cx), abs(py - cy)) - 1):
            cx += sx
            cy += sy
            i -= 1
            out[i] = (cy - 1) * w_ + (cx - 1)
        i -= 1
        c = p
    return out


@nb.njit(cache=True, error_model='numpy')
def _astar_kernel(blocked, sx, sy, gx, gy):
    """A* from cell (sx, sy) to (gx, gy). Returns (flat cell indices start..goal, cost in cells);
    an empty array and inf when the goal cannot be reached."""
    w_ = blocked.shape[1]
    free, pw = _padded(blocked)
    n = free.size
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int32)
    cap = 1 << 14
    keys = np.empty(cap, np.int64)
    vals = np.empty(cap, np.int32)
    start = (sy + 1) * pw + sx + 1
    goal = (gy + 1) * pw + gx + 1
    g[start] = 0.0
    size = _heap_push(keys, vals, 0, _key(_octile(gx - sx, gy - sy), _octile(gx - sx, gy - sy)), start)
    # Neighbour steps: 4 orthogonal, then 4 diagonal whose orthogonal parts are steps a, b.
    dxs = (1, -1, 0, 0, 1, 1, -1, -1)
    dys = (0, 0, 1, -1, 1, -1, 1, -1)
    offs = (1, -1, pw, -pw, pw + 1, -pw + 1, pw - 1, -pw - 1)
    oa = (0, 0, 0, 0, 0, 0, 1, 1)
    ob = (0, 0, 0, 0, 2, 3, 2, 3)
    found = False
    while size > 0:
        cur = vals[0]
        size = _heap_pop(keys, vals, size)
        if free[cur] == 2:
            continue  # stale entry (lazy deletion)
        free[cur] = 2
        if cur == goal:
            found = True
            break
        gc = g[cur]
        cy = cur // pw
        tx = gx + 1 - (cur - cy * pw)  # offset to the goal, for the heuristic
        ty = gy + 1 - cy
        for k in range(8):
            nidx = cur + offs[k]
            if free[nidx] != 1:
                continue
            if k >= 4:
                # No corner cutting: both orthogonal neighbours of a diagonal step are free.
                if free[cur + offs[oa[k]]] == 0 or free[cur + offs[ob[k]]] == 0:
                    continue
                ng = gc + 1.4142135623730951
            else:
                ng = gc + 1.0
            if ng < g[nidx]:
                g[nidx] = ng
                parent[nidx] = cur
                hn = _octile(tx - dxs[k], ty - dys[k])
                if size == cap:
                    keys, vals, cap = _heap_grow(keys, vals, size)
                size = _heap_push(keys, vals, size, _key(ng + hn, hn), nidx)
    if not found:
        return np.empty(0, np.int64), np.inf
    return _unpack_path(parent, start, goal, pw, w_), g[goal]


@nb.njit(cache=True, error_model='numpy')
def _jump_straight(free, cur, d, side, goal):
    """From ``cur`` step by ``d`` (an orthogonal offset) until a wall (-1), the goal, or a
    cell with a forced neighbour on either side (offset ``side``): a free side cell whose
    diagonal from the previous cell was a corner cut."""
    while True:
        prev = cur
        cur += d
        if free[cur] == 0:
            return -1
        if cur == goal:
            return cur
        if (free[cur + side] != 0 and free[prev + side] == 0) or (free[cur - side] != 0 and free[prev - side] == 0):
            return cur


@nb.njit(cache=True, error_model='numpy')
def _jump(free, cur, dx, dy, pw, goal):
    """Jump-point search step from ``cur`` in direction (dx, dy) without corner cutting
    (Harabor & Grastien); returns the next jump point's padded index or -1."""
    if dx == 0 or dy == 0:
        d = dx + dy * pw
        side = pw if dy == 0 else 1
        return _jump_straight(free, cur, d, side, goal)
    ox = dx
    oy = dy * pw
    while True:
        if free[cur + ox] == 0 or free[cur + oy] == 0:
            return -1  # the diagonal step would cut a corner
        cur += ox + oy
        if free[cur] == 0:
            return -1
        if cur == goal:
            return cur
        # A diagonal cell is a jump point when a straight jump from it finds one.
        if _jump_straight(free, cur, ox, pw, goal) >= 0 or _jump_straight(free, cur, oy, 1, goal) >= 0:
            return cur


@nb.njit(cache=True, error_model='numpy')
def _jps_kernel(blocked, sx, sy, gx, gy):
    """A* over jump points (same graph, costs and heuristic as ``_astar_kernel``, so the same
    optimal cost; far fewer heap operations on open floors). Same returns."""
    w_ = blocked.shape[1]
    free, pw = _padded(blocked)
    n = free.size
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int32)
    cap = 1 << 12
    keys = np.empty(cap, np.int64)
    vals = np.empty(cap, np.int32)
    start = (sy + 1) * pw + sx + 1
    goal = (gy + 1) * pw + gx + 1
    g[start] = 0.0
    size = _heap_push(keys, vals, 0, _key(_octile(gx - sx, gy - sy), _octile(gx - sx, gy - sy)), start)
    dirs = np.empty((8, 2), np.int64)
    found = False
    while size > 0:
        cur = np.int64(vals[0])
        size = _heap_pop(keys, vals, size)
        if free[cur] == 2:
            continue
        free[cur] = 2
        if cur == goal:
            found = True
            break
        cy = cur // pw
        cx = cur - cy * pw
        nd = 0
        par = parent[cur]
        if par < 0:  # the start: every direction
            for ddx in (-1, 0, 1):
                for ddy in (-1, 0, 1):
                    if ddx != 0 or ddy != 0:
                        dirs[nd, 0] = ddx
                        dirs[nd, 1] = ddy
                        nd += 1
        else:
            py = par // pw
            px = par - py * pw
            dx = 1 if cx > px else (-1 if cx < px else 0)
            dy = 1 if cy > py else (-1 if cy < py else 0)
            # Natural successors: straight on and, after a diagonal, its two straight parts.
            dirs[0, 0] = dx
            dirs[0, 1] = dy
            nd = 1
            if dx != 0 and dy != 0:
                dirs[1, 0] = dx
                dirs[1, 1] = 0
                dirs[2, 0] = 0
                dirs[2, 1] = dy
                nd = 3
            else:
                # After a straight move: both sides and the diagonals ahead (forced when the
                # cell behind the side cell is blocked; the jump itself rejects blocked steps).
                qx, qy = dy, dx  # a perpendicular
                for s in (-1, 1):
                    dirs[nd, 0] = s * qx
                    dirs[nd, 1] = s * qy
                    dirs[nd + 1, 0] = dx + s * qx
                    dirs[nd + 1, 1] = dy + s * qy
                    nd += 2
        gc = g[cur]
        for k in range(nd):
            j = _jump(free, cur, dirs[k, 0], dirs[k, 1], pw, goal)
            if j < 0 or free[j] == 2:
                continue
            jy = j // pw
            jx = j - jy * pw
            steps = max(abs(jx - cx), abs(jy - cy))
            ng = gc + (steps * 1.4142135623730951 if dirs[k, 0] != 0 and dirs[k, 1] != 0 else float(steps))
            if ng < g[j]:
                g[j] = ng
                parent[j] = cur
                hn = _octile(gx + 1 - jx, gy + 1 - jy)
                if size == cap:
                    keys, vals, cap = _heap_grow(keys, vals, size)
                size = _heap_push(keys, vals, size, _key(ng + hn, hn), j)
    if not found:
        return np.empty(0, np.int64), np.inf
    return _unpack_path(parent, start, goal, pw, w_), g[goal]


@nb.njit(cache=True, error_model='numpy')
def _is_blocked(blocked, ix, iy):
    h_, w_ = blocked.shape
    if ix < 0 or iy < 0 or ix >= w_ or iy >= h_:
        return True  # outside the map is a wall
    return blocked[iy, ix] != 0


@nb.njit(cache=True, error_model='numpy')
def _segment_free(blocked, x0, y0, x1, y1):
    """True when every cell the segment (x0, y0)-(x1, y1) touches is free (grid traversal of
    Amanatides & Woo; passing exactly through a cell corner checks both side cells too)."""
    ix = int(math.floor(x0))
    iy = int(math.floor(y0))
    ex = int(math.floor(x1))
    ey = int(math.floor(y1))
    dx = x1 - x0
    dy = y1 - y0
    sx = 1 if dx > 0 else (-1 if dx < 0 else 0)
    sy = 1 if dy > 0 else (-1 if dy < 0 else 0)
    tdx = abs(1.0 / dx) if dx != 0 else np.inf
    tdy = abs(1.0 / dy) if dy != 0 else np.inf
    if dx > 0:
        tmx = (ix + 1 - x0) * tdx
    elif dx < 0:
        tmx = (x0 - ix) * tdx
    else:
        tmx = np.inf
    if dy > 0:
        tmy = (iy + 1 - y0) * tdy
    elif dy < 0:
        tmy = (y0 - iy) * tdy
    else:
        tmy = np.inf
    steps = abs(ex - ix) + abs(ey - iy) + 2
    for _ in range(steps):
        if _is_blocked(blocked, ix, iy):
            return False
        if ix == ex and iy == ey:
            return True
        tie = 1e-9 * max(1.0, min(tmx, tmy))
        if tmx < tmy - tie:
            if tmx > 1.0:
                return True
            ix += sx
            tmx += tdx
        elif tmy < tmx - tie:
            if tmy > 1.0:
                return True
            iy += sy
            tmy += tdy
        else:
            if tmx > 1.0:
                return True
            # Through a corner: the two cells beside it are touched as well.
            if _is_blocked(blocked, ix + sx, iy) or _is_blocked(blocked, ix, iy + sy):
                return False
            ix += sx
            iy += sy
            tmx += tdx
            tmy += tdy
    return True


@nb.njit(cache=True, error_model='numpy')
def _shortcut(blocked, pts):
    """Greedy shortcut: from each kept vertex, jump to the farthest following vertex of an
    unbroken visible run. Returns the indices of the kept vertices (first and last kept)."""
    n = pts.shape[0]
    keep = np.empty(n, np.int64)
    keep[0] = 0
    m = 1
    i = 0
    while i < n - 1:
        j = i + 1
        while j + 1 < n and _segment_free(blocked, pts[i, 0], pts[i, 1], pts[j + 1, 0], pts[j + 1, 1]):
            j += 1
        keep[m] = j
        m += 1
        i = j
    return keep[:m]


@nb.njit(cache=True, error_model='numpy')
def _mark_points(blocked, pts, r):
    """Block every cell whose centre lies within ``r`` (cells) of a point, in place."""
    h_, w_ = blocked.shape
    r2 = r * r
    for k in range(pts.shape[0]):
        px = pts[k, 0]
        py = pts[k, 1]
        # The cell holding the hit is blocked whatever r is (the hit is an obstacle).
        hx = int(math.floor(px))
        hy = int(math.floor(py))
        if 0 <= hx < w_ and 0 <= hy < h_:
            blocked[hy, hx] = 1
        x_lo = max(0, int(math.floor(px - r - 0.5)))
        x_hi = min(w_ - 1, int(math.ceil(px + r - 0.5)))
        y_lo = max(0, int(math.floor(py - r - 0.5)))
        y_hi = min(h_ - 1, int(math.ceil(py + r - 0.5)))
        for iy in range(y_lo, y_hi + 1):
            cy = iy + 0.5 - py
            for ix in range(x_lo, x_hi + 1):
                cx = ix + 0.5 - px
                if cx * cx + cy * cy < r2:
                    blocked[iy, ix] = 1


@nb.njit(cache=True, error_model='numpy')
def _nearest_free(blocked, px, py, rmax):
    """The free cell whose centre is nearest to point (px, py), within ``rmax`` cells;
    (-1, -1) if none. Ties go to the first cell in row-major order (deterministic)."""
    h_, w_ = blocked.shape
    best = np.inf
    bx = -1
    by = -1
    x_lo = max(0, int(math.floor(px - rmax - 0.5)))
    x_hi = min(w_ - 1, int(math.ceil(px + rmax - 0.5)))
    y_lo = max(0, int(math.floor(py - rmax - 0.5)))
    y_hi = min(h_ - 1, int(math.ceil(py + rmax - 0.5)))
    r2 = rmax * rmax
    for iy in range(y_lo, y_hi + 1):
        cy = iy + 0.5 - py
        for ix in range(x_lo, x_hi + 1):
            if blocked[iy, ix]:
                continue
            cx = ix + 0.5 - px
            d2 = cx * cx + cy * cy
            if d2 <= r2 and d2 < best:
                best = d2
                bx = ix
                by = iy
    return bx, by


# --- grid-level API (cells) -------------------------------------------------------------

def astar_grid(blocked: np.ndarray, start_cell, goal_cell, jump_points: bool = True) -> tuple[np.ndarray, float]:
    """Shortest 8-connected octile path on a grid (no corner cutting).

    ``blocked``: (H, W) bool/uint8, ``blocked[iy, ix]``; ``start_cell``/``goal_cell``: (ix, iy),
    both free. ``jump_points`` picks jump-point search over plain A* (same cost; the cells of
    equally short paths may differ). Returns ``(cells (N, 2) int64 as (ix, iy), one per step,
    from start to goal, cost in cells)``. Raises ``PlanningError`` when the goal cannot be reached.
    """
    grid = np.ascontiguousarray(blocked, dtype=np.uint8)
    h, w = grid.shape
    (sx, sy), (gx, gy) = (int(v) for v in start_cell), (int(v) for v in goal_cell)
    for name, (x, y) in (("start", (sx, sy)), ("goal", (gx, gy))):
        if not (0 <= x < w and 0 <= y < h):
            raise PlanningError(f"{name} cell ({x}, {y}) is outside the {w} x {h} grid")
        if grid[y, x]:
            raise PlanningError(f"{name} cell ({x}, {y}) is blocked")
    idx, cost = (_jps_kernel if jump_points else _astar_kernel)(grid, sx, sy, gx, gy)
    if idx.size == 0:
        raise PlanningError(f"goal cell ({gx}, {gy}) is unreachable from start cell ({sx}, {sy})")
    iy, ix = np.divmod(idx, w)
    return np.stack([ix, iy], axis=1), float(cost)


def segment_free(blocked: np.ndarray, a, b) -> bool:
    """True when the segment a-b (continuous cell coordinates) touches no blocked cell."""
    grid = np.ascontiguousarray(blocked, dtype=np.uint8)
    return bool(_segment_free(grid, float(a[0]), float(a[1]), float(b[0]), float(b[1])))


# --- the planner ------------------------------------------------------------------------

class AStarPlanner:
    """``plan(world, start_xy, goal_xy, scan_points=None) -> (N, 2)`` path in metres.

    The inflated static grid is cached per world (by identity), so a call only copies it
    and adds the scan layer. ``path[0]`` is ``start_xy`` and ``path[-1]`` is ``goal_xy``
    exactly; every segment between them stays out of blocked cells, except the first (last)
    one when the start (goal) lay inside the inflation and was snapped to the nearest free
    cell, because that is where the robot (goal) is.
    """

    def __init__(self, robot: RobotParams | None = None, params: AStarParams | None = None):
        self.robot = robot if robot is not None else RobotParams.load()
        self.params = params if params is not None else AStarParams()
        self._static: "weakref.WeakKeyDictionary[World, np.ndarray]" = weakref.WeakKeyDictionary()

    @property
    def inflation_radius(self) -> float:
        """Robot radius + margin [m]: cells with a centre closer than this to an obstacle are blocked."""
        return self.robot.radius + self.params.inflation_margin

    def blocked_grid(self, world: World, scan_points: np.ndarray | None = None) -> np.ndarray:
        """(H, W) uint8 grid the search runs on: the inflated map plus, when the obstacle layer
        is on, the scan hits ``scan_points`` ((M, 2) metres, map frame) inflated the same way."""
        static = self._static.get(world)
        if static is None:
            static = world.inflated(self.inflation_radius).astype(np.uint8)
            static.setflags(write=False)
            self._static[world] = static
        if scan_points is None or not self.params.obstacle_layer:
            return static
        pts = np.asarray(scan_points, dtype=np.float64).reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        grid = static.copy()
        if pts.size:
            cells = (pts - np.asarray(world.origin)) / world.resolution
            _mark_points(grid, np.ascontiguousarray(cells), self.inflation_radius / world.resolution)
        return grid

    def plan(self, world: World, start_xy, goal_xy, scan_points: np.ndarray | None = None) -> np.ndarray:
        """Plan from ``start_xy`` to ``goal_xy`` (metres, map frame) around the map and the scan hits.

        Raises ``PlanningError`` (one line) when the start or goal is outside the map, lies
        deeper than ``snap_distance`` in the inflation, the goal is inside the inflation and
        ``snap_goal`` is off, or no path exists.
        """
        start = _xy(start_xy, "start")
        goal = _xy(goal_xy, "goal")
        grid = self.blocked_grid(world, scan_points)
        org, res = np.asarray(world.origin), world.resolution
        s_c = (start - org) / res
        g_c = (goal - org) / res
        s_cell, s_snapped = self._free_cell(world, grid, start, s_c, "start", snap=True)
        g_cell, g_snapped = self._free_cell(world, grid, goal, g_c, "goal", snap=self.params.snap_goal)
        kernel = _jps_kernel if self.params.jump_points else _astar_kernel
        idx, _ = kernel(grid, s_cell[0], s_cell[1], g_cell[0], g_cell[1])
        if idx.size == 0:
            raise PlanningError(
                f"goal ({goal[0]:.2f}, {goal[1]:.2f}) is unreachable from start ({start[0]:.2f}, {start[1]:.2f}) "
                f"on map '{world.name}': no path through free space inflated by {self.inflation_radius:.2f} m")
        iy, ix = np.divmod(idx, grid.shape[1])
        pts = np.stack([ix, iy], axis=1).astype(np.float64) + 0.5
        # The exact start/goal replace their cell centres when they lie in a free cell: a step
        # from anywhere in a cell to a neighbour's centre touches only cells the grid step
        # touches, so the path stays free. A snapped point is kept in front (behind) instead.
        if not s_snapped:
            pts[0] = s_c
        if not g_snapped:
            pts[-1] = g_c
        if self.params.smoothing and len(pts) > 2:
            pts = pts[_shortcut(grid, pts)]
        path = pts * res + org
        if s_snapped:
            path = np.vstack([start, path])
        if g_snapped:
            path = np.vstack([path, goal])
        if len(path) == 1:  # start and goal in one cell, not snapped
            path = np.vstack([start, goal])
        return path

    def _free_cell(self, world, grid, xy, c, name, snap):
        h, w = grid.shape
        cell = (int(math.floor(c[0])), int(math.floor(c[1])))
        if not (0 <= cell[0] < w and 0 <= cell[1] < h):
            raise PlanningError(
                f"{name} ({xy[0]:.2f}, {xy[1]:.2f}) is outside map '{world.name}' "
                f"([{world.origin[0]:.2f}, {world.origin[0] + world.width_m:.2f}] x "
                f"[{world.origin[1]:.2f}, {world.origin[1] + world.height_m:.2f}] m)")
        if not grid[cell[1], cell[0]]:
            return cell, False
        if not snap:
            raise PlanningError(f"{name} ({xy[0]:.2f}, {xy[1]:.2f}) lies inside the inflated obstacles "
                                f"(radius {self.inflation_radius:.2f} m) and snap_goal is off")
        bx, by = _nearest_free(grid, float(c[0]), float(c[1]), self.params.snap_distance / world.resolution)
        if bx < 0:
            raise PlanningError(f"{name} ({xy[0]:.2f}, {xy[1]:.2f}) has no free cell within snap_distance "
                                f"{self.params.snap_distance:.2f} m (inflation radius {self.inflation_radius:.2f} m)")
        return (int(bx), int(by)), True


def _xy(v, name) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.size < 2 or not np.all(np.isfinite(a[:2])):
        raise PlanningError(f"{name} {v!r} must be a finite (x, y) position in metres")
    return a[:2].copy()
