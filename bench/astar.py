"""A* global planner: plan time on the office map and on a 1000 x 1000 random grid.

Every planner searches the same inflated grid (robot radius + margin) between the same
cells, in the same process:
- ``arena``: ``AStarPlanner.plan`` (numba kernel over jump points, or plain A*, on the cached
  static grid, + smoothing), and the search alone (``astar_grid``),
- ``python``: a plain-Python ``heapq`` A* on the same 8-connected octile graph (the baseline),
- ``pyastar2d`` (C++, PyPI) when importable; its diagonal steps cost 1, so its paths are
  not octile-shortest, and it allows corner cutting.
Times are medians over repeats (the machine is shared and noisy); ratios are against the
Python baseline of the same run. Last line: ``RESULT astar_1000_ms=<n> ms``.

    .venv/bin/python bench/astar.py [--repeats 7] [--python-repeats 1]
"""
from __future__ import annotations

import argparse
import heapq
import math
import statistics
import time

import numpy as np

from arena_planners.astar import AStarParams, AStarPlanner, astar_grid
from arena_sim.types import RobotParams
from arena_sim.world import World

try:
    import pyastar2d
except ImportError:  # optional bench extra
    pyastar2d = None


def python_astar(blocked: np.ndarray, start, goal) -> float:
    """Plain-Python A* (heapq, lazy deletion), same graph as arena's: 8-connected, octile
    costs, no corner cutting. Returns the path cost in cells."""
    h, w = blocked.shape
    free = ~blocked.astype(bool)
    grid = free.tolist()
    sx, sy = start
    gx, gy = goal
    r2 = math.sqrt(2.0)

    def octile(x, y):
        ax, ay = abs(gx - x), abs(gy - y)
        return max(ax, ay) - min(ax, ay) + r2 * min(ax, ay)

    g = {(sx, sy): 0.0}
    closed = set()
    heap = [(octile(sx, sy), octile(sx, sy), sx, sy)]
    steps = ((1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0),
             (1, 1, r2), (1, -1, r2), (-1, 1, r2), (-1, -1, r2))
    while heap:
        _, _, x, y = heapq.heappop(heap)
        if (x, y) in closed:
            continue
        closed.add((x, y))
        if (x, y) == (gx, gy):
            return g[(x, y)]
        gc = g[(x, y)]
        for dx, dy, c in steps:
            nx, ny = x + dx, y + dy
            if not (0 <= nx < w and 0 <= ny < h) or not grid[ny][nx] or (nx, ny) in closed:
                continue
            if dx and dy and not (grid[y][nx] and grid[ny][x]):
                continue
            ng = gc + c
            if ng < g.get((nx, ny), math.inf):
                g[(nx, ny)] = ng
                hn = octile(nx, ny)
                heapq.heappush(heap, (ng + hn, hn, nx, ny))
    raise RuntimeError("python baseline: goal unreachable")


def random_world(n: int = 1000, seed: int = 0, rects: int = 500, resolution: float = 0.05) -> World:
    """n x n grid with seeded random rectangles (sides 4..40 cells), corners kept clear."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((n, n), dtype=bool)
    for _ in range(rects):
        x, y = rng.integers(0, n, size=2)
        w, h = rng.integers(4, 41, size=2)
        occ[y:y + h, x:x + w] = True
    c = 40
    occ[:c, :c] = occ[-c:, -c:] = False
    return World(occupied=occ, resolution=resolution, origin=(0.0, 0.0), name=f"random{n}")


def median_ms(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts) * 1e3


def bench_case(label, world, start_xy, goal_xy, repeats, py_repeats, margin):
    rows = []
    for jps, smoothing in ((True, True), (True, False), (False, True)):
        params = AStarParams.load(overrides={"smoothing": smoothing, "jump_points": jps, "inflation_margin": margin})
        planner = AStarPlanner(RobotParams.load(), params)
        planner.plan(world, start_xy, goal_xy)  # JIT load + static-grid cache
        ms = median_ms(lambda: planner.plan(world, start_xy, goal_xy), repeats)
        rows.append((f"arena plan ({'jump points' if jps else 'plain A*'}, "
                     f"smoothing {'on' if smoothing else 'off'})", ms))
    blocked = planner.blocked_grid(world).astype(bool)
    s = tuple(int(v) for v in world.world_to_cell(start_xy))
    g = tuple(int(v) for v in world.world_to_cell(goal_xy))
    _, cost = astar_grid(blocked, s, g)
    _, cost_plain = astar_grid(blocked, s, g, jump_points=False)
    assert abs(cost - cost_plain) < 1e-6 * cost
    for jps in (True, False):
        ms = median_ms(lambda: astar_grid(blocked, s, g, jump_points=jps), repeats)
        rows.append((f"arena astar_grid, search only ({'jump points' if jps else 'plain A*'})", ms))
    py_cost = None

    def run_py():
        nonlocal py_cost
        py_cost = python_astar(blocked, s, g)
    py_ms = median_ms(run_py, py_repeats)
    rows.append(("plain-Python heapq A*", py_ms))
    if pyastar2d is not None:
        weights = np.where(blocked, np.inf, 1.0).astype(np.float32)
        pyastar2d.astar_path(weights, (s[1], s[0]), (g[1], g[0]), allow_diagonal=True)
        pa_ms = median_ms(lambda: pyastar2d.astar_path(weights, (s[1], s[0]), (g[1], g[0]), allow_diagonal=True),
                          repeats)
        rows.append(("pyastar2d 8-conn (C++)", pa_ms))
    assert abs(py_cost - cost) < 1e-6 * max(1.0, cost), (py_cost, cost)  # same graph, same optimum
    print(f"\n{label}: grid {blocked.shape[1]} x {blocked.shape[0]}, inflation {planner.inflation_radius:.2f} m "
          f"({blocked.mean():.0%} blocked), cells {s} -> {g}, "
          f"octile cost {cost:.3f} cells (= {cost * world.resolution:.2f} m), python baseline agrees")
    print(f"  {'planner':52s} {'median ms':>10s} {'vs python':>10s}")
    for name, ms in rows:
        print(f"  {name:52s} {ms:10.2f} {py_ms / ms:9.1f}x")
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--python-repeats", type=int, default=1)
    args = ap.parse_args()
    office = World.from_name_or_path("office")
    # Bottom-left room to top-right room: the path crosses the corridor and several doors.
    # The shipped inflation margin (params/global_planner.yaml).
    bench_case("office", office, (1.5, 1.5), (23.5, 23.5), args.repeats, max(3, args.python_repeats),
               AStarParams.load().inflation_margin)
    world = random_world()
    far = world.width_m - 0.5
    # A fixed 0.35 m inflation (margin 0.05 m), so the benchmark grid does not change with the
    # parameter file and 20% rectangles still leave a way through.
    rows = bench_case("random 1000 x 1000 (20% rectangles)", world, (0.5, 0.5), (far, far), args.repeats,
                      args.python_repeats, 0.05)
    print(f"RESULT astar_1000_ms={rows[0][1]:.1f} ms")


if __name__ == "__main__":
    main()
