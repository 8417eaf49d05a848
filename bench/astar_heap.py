"""A*'s open list: our hand-written 4-ary heap against numba's ``heapq``, in the same search.

Both kernels are the plain (not jump-point) A* of ``arena_planners.astar._astar_kernel``: the
same grid, keys (f, then h, packed in one int64), lazy deletion and neighbour order. The only
difference is the open list: ``arena`` is the 4-ary heap on two preallocated arrays (keys,
cell indices), ``heapq`` is numba's typed ``heapq`` on a list of (key, cell) tuples, the binary
heap the standard library would give. Both must return the same cost. Cases: the office map
(inflated as the planner does) corner to corner, and a 1000 x 1000 random grid (30 % blocked).
Times are medians over repeats, run alternately in one process. Last line:
``RESULT astar_heap_speedup=<heapq time / 4-ary time on the 1000 grid> x``.

    .venv/bin/python bench/astar_heap.py [--repeats 9]
"""
from __future__ import annotations

import argparse
import heapq
import statistics
import sys
import time
from pathlib import Path

import numba as nb
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from arena_planners.astar import (AStarPlanner, _astar_kernel, _key, _octile, _padded,  # noqa: E402
                                  _unpack_path)
from arena_sim.world import World  # noqa: E402


@nb.njit(cache=True, error_model='numpy')
def _astar_heapq(blocked, sx, sy, gx, gy):
    """``_astar_kernel`` with numba's heapq as the open list (returns the same values)."""
    w_ = blocked.shape[1]
    free, pw = _padded(blocked)
    n = free.size
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int32)
    start = (sy + 1) * pw + sx + 1
    goal = (gy + 1) * pw + gx + 1
    g[start] = 0.0
    heap = [(_key(_octile(gx - sx, gy - sy), _octile(gx - sx, gy - sy)), np.int64(start))]
    dxs = (1, -1, 0, 0, 1, 1, -1, -1)
    dys = (0, 0, 1, -1, 1, -1, 1, -1)
    offs = (1, -1, pw, -pw, pw + 1, -pw + 1, pw - 1, -pw - 1)
    oa = (0, 0, 0, 0, 0, 0, 1, 1)
    ob = (0, 0, 0, 0, 2, 3, 2, 3)
    found = False
    while len(heap) > 0:
        cur = heapq.heappop(heap)[1]
        if free[cur] == 2:
            continue
        free[cur] = 2
        if cur == goal:
            found = True
            break
        gc = g[cur]
        cy = cur // pw
        tx = gx + 1 - (cur - cy * pw)
        ty = gy + 1 - cy
        for k in range(8):
            nidx = cur + offs[k]
            if free[nidx] != 1:
                continue
            if k >= 4:
                if free[cur + offs[oa[k]]] == 0 or free[cur + offs[ob[k]]] == 0:
                    continue
                ng = gc + 1.4142135623730951
            else:
                ng = gc + 1.0
            if ng < g[nidx]:
                g[nidx] = ng
                parent[nidx] = cur
                hn = _octile(tx - dxs[k], ty - dys[k])
                heapq.heappush(heap, (_key(ng + hn, hn), np.int64(nidx)))
    if not found:
        return np.empty(0, np.int64), np.inf
    return _unpack_path(parent, start, goal, pw, w_), g[goal]


def cases() -> list[tuple[str, np.ndarray, tuple[int, int], tuple[int, int]]]:
    world = World.from_name_or_path("office")
    office = AStarPlanner().blocked_grid(world)
    free = np.argwhere(office == 0)
    a, b = free[0], free[-1]  # (row, col) of two far free cells
    rng = np.random.default_rng(0)
    grid = (rng.random((1000, 1000)) < 0.3).astype(np.uint8)
    grid[0, :2] = grid[:2, 0] = 0
    grid[-1, -2:] = grid[-2:, -1] = 0
    return [("office", office, (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))),
            ("random_1000", grid, (0, 0), (999, 999))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args()
    kernels = {"arena 4-ary": _astar_kernel, "numba heapq": _astar_heapq}
    speedup = None
    print("| case | open list | median ms | cost [cells] | heapq / 4-ary |")
    print("|---|---|---:|---:|---:|")
    for name, grid, (sx, sy), (gx, gy) in cases():
        grid = np.ascontiguousarray(grid, dtype=np.uint8)
        times = {k: [] for k in kernels}
        costs = {}
        for k, fn in kernels.items():  # compile, and the cost to compare
            costs[k] = fn(grid, sx, sy, gx, gy)[1]
        if costs["arena 4-ary"] != costs["numba heapq"]:
            print(f"error: {name}: costs differ {costs}", file=sys.stderr)
            return 1
        for _ in range(args.repeats):  # alternate, so drifting load hits both alike
            for k, fn in kernels.items():
                t0 = time.perf_counter()
                fn(grid, sx, sy, gx, gy)
                times[k].append(time.perf_counter() - t0)
        med = {k: 1e3 * statistics.median(v) for k, v in times.items()}
        ratio = med["numba heapq"] / med["arena 4-ary"]
        for k in kernels:
            extra = f"{ratio:.2f}" if k == "numba heapq" else "1.00"
            print(f"| {name} | {k} | {med[k]:.2f} | {costs[k]:.1f} | {extra} |")
        if name == "random_1000":
            speedup = ratio
    print(f"RESULT astar_heap_speedup={speedup:.2f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
