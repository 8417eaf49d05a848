"""Exact Euclidean distance transform of an occupancy grid (Felzenszwalb & Huttenlocher, 2012).

``scipy.ndimage.distance_transform_edt`` gives the same numbers, but a training run draws a new
world every episode and scipy's feature transform was 40 % of that (3 ms of 8 ms for a 240 x 240
grid); this separable lower-envelope pass is linear in the cells and compiled
(bench/distance_field.py measures both).
"""
from __future__ import annotations

import numpy as np
from numba import njit

_FAR = 1e10  # cells: "no occupied cell in this column" (finite, so the envelope arithmetic has no inf - inf)


@njit(cache=True)
def _envelope(f, out, v, z):
    """out[q] = min_p (q - p)^2 + f[p] for one line (the lower envelope of parabolas)."""
    n = f.shape[0]
    k = 0
    v[0] = 0
    z[0] = -np.inf
    z[1] = np.inf
    for q in range(1, n):
        p = v[k]
        s = ((f[q] + q * q) - (f[p] + p * p)) / (2.0 * (q - p))
        while s <= z[k]:  # z[0] = -inf ends the loop at k = 0
            k -= 1
            p = v[k]
            s = ((f[q] + q * q) - (f[p] + p * p)) / (2.0 * (q - p))
        k += 1
        v[k] = q
        z[k] = s
        z[k + 1] = np.inf
    k = 0
    for q in range(n):
        while z[k + 1] < q:
            k += 1
        p = v[k]
        out[q] = (q - p) * (q - p) + f[p]


@njit(cache=True)
def _squared_edt(occupied):
    h, w = occupied.shape
    # Columns: cells to the nearest occupied cell up or down (two sweeps, row by row for the cache).
    g = np.empty((h, w))
    for x in range(w):
        g[0, x] = 0.0 if occupied[0, x] else _FAR
    for y in range(1, h):
        for x in range(w):
            g[y, x] = 0.0 if occupied[y, x] else g[y - 1, x] + 1.0
    for y in range(h - 2, -1, -1):
        for x in range(w):
            if g[y + 1, x] + 1.0 < g[y, x]:
                g[y, x] = g[y + 1, x] + 1.0
    # Rows: the lower envelope of the columns' parabolas.
    f, v, z = np.empty(w), np.empty(w, dtype=np.int64), np.empty(w + 1)
    d = np.empty((h, w))
    for y in range(h):
        for x in range(w):
            f[x] = g[y, x] * g[y, x]
        _envelope(f, d[y], v, z)
    return d


def distance_transform(occupied: np.ndarray) -> np.ndarray:
    """Distance in cells from every cell centre to the nearest occupied cell centre (0 on occupied
    cells), as ``scipy.ndimage.distance_transform_edt(~occupied)``; the grid needs an occupied cell."""
    occupied = np.ascontiguousarray(occupied, dtype=np.bool_)
    if not occupied.any():
        raise ValueError("distance_transform needs at least one occupied cell")
    return np.sqrt(_squared_edt(occupied))


@njit(cache=True)
def _clearance(sq, res):
    h, w = sq.shape
    out = np.empty((h, w))
    half = 0.5 * res
    for y in range(h):
        by = min(y + 0.5, h - y - 0.5) * res
        for x in range(w):
            d = max(np.sqrt(sq[y, x]) * res - half, 0.0)
            out[y, x] = min(d, min(by, min(x + 0.5, w - x - 0.5) * res))
    return out


def wall_clearance(occupied: np.ndarray, resolution: float) -> np.ndarray:
    """Metres from every cell centre to the nearest occupied cell's boundary (its centre's distance
    less half a cell, at least 0) or to the grid's edge, whichever is nearer (outside counts as
    occupied): ``World.distance``. One compiled pass after the transform: on a 240 x 240 training
    world numpy's whole-grid passes cost three quarters as much as the transform (field 2.6 ms
    instead of 3.3, measured with the machine busy)."""
    occupied = np.ascontiguousarray(occupied, dtype=np.bool_)
    h, w = occupied.shape
    sq = _squared_edt(occupied) if occupied.any() else np.full((h, w), np.inf)
    return _clearance(sq, float(resolution))
