"""DWA's per-call arithmetic as compiled loops, bit for bit the numpy formulation it replaced.

``DWAPlanner.compute`` calls these; ``arena_planners/dwa_numpy.py`` keeps the vectorised numpy
formulation as the reference, and test_local_dwa_compiled holds the two to the same command
(and the same arrays) on recorded and random observations. Bit for bit means the same IEEE
operations in the same order, so each kernel names the numpy expression it evaluates. Where
numpy's result depends on its own algorithm, the kernel reproduces that algorithm:

- ``np.linspace``: ``geometry.linspace``;
- ``np.union1d(s, [0])``: sorted, with equal values once;
- ``np.minimum``, ``np.clip``, ``np.argmin``: a nan wins.

numpy's arctan2 is its own SIMD kernel, which differs from libm's atan2 in the last bit on some
inputs; the bearings therefore stay numpy calls in ``DWAPlanner.compute``. sin, cos, sqrt and
hypot agree with numpy's (on 2 million random inputs here; the kernel tests hold each result).
The point: DWA took 0.95 ms per step inside the lockstep graph, most of it numpy's per-call
overhead on arrays of 150 elements.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from arena_planners.geometry import cell_key, linspace, project_on_polyline


@njit(cache=True, inline="always")
def _min(a: float, b: float) -> float:
    """np.minimum: a nan in either wins."""
    if a != a or b != b:
        return a + b
    return a if a < b else b


@njit(cache=True, inline="always")
def _max(a: float, b: float) -> float:
    """np.maximum: a nan in either wins."""
    if a != a or b != b:
        return a + b
    return a if a > b else b


@njit(cache=True)
def samples(lo: float, hi: float, n: int) -> np.ndarray:
    """n evenly spaced values in [lo, hi], plus 0 when it lies inside (``dwa_numpy.samples``)."""
    s = linspace(lo, hi, n)
    if not (lo < 0.0 < hi):
        return s
    merged = np.empty(n + 1)  # np.union1d: sorted, equal values once (s is sorted already)
    k, m, zero_done = 0, 0, False
    while k < n or not zero_done:
        if not zero_done and (k == n or s[k] >= 0.0):
            val, zero_done = 0.0, True
        else:
            val = s[k]
            k += 1
        if m == 0 or val != merged[m - 1]:
            merged[m] = val
            m += 1
    return merged[:m]


@njit(cache=True)
def velocity_grid(v_lo: float, v_hi: float, nv: int, w_lo: float, w_hi: float, nw: int):
    """The (v, w) sample grid, v-major: np.repeat(vs, len(ws)), np.tile(ws, len(vs))."""
    vs, ws = samples(v_lo, v_hi, nv), samples(w_lo, w_hi, nw)
    n = len(vs) * len(ws)
    v, w = np.empty(n), np.empty(n)
    for i in range(len(vs)):
        for j in range(len(ws)):
            v[i * len(ws) + j], w[i * len(ws) + j] = vs[i], ws[j]
    return v, w


@njit(cache=True, inline="always")
def arc_end(v: float, w: float, t: float):
    """``dwa.arc_ends`` for one arc: (x, y) after t seconds of constant (v, w)."""
    if abs(w) < 1e-9:
        return v * t, 0.0
    th = w * t
    return v * math.sin(th) / w, v * (1.0 - math.cos(th)) / w


@njit(cache=True)
def arc_end_points(v: np.ndarray, w: np.ndarray, t: float):
    """``dwa.arc_ends(v, w, t)``'s x and y."""
    x, y = np.empty(v.shape[0]), np.empty(v.shape[0])
    for i in range(v.shape[0]):
        x[i], y[i] = arc_end(v[i], w[i], t)
    return x, y


@njit(cache=True)
def split_hits(pts: np.ndarray, reach_sq: float, exact_sq: float, margin_sq: float, cell: float):
    """The hits DWA checks arcs against (``dwa_numpy`` lines ``near`` .. ``inside``).

    Hits with x^2 + y^2 <= reach_sq are kept; of them, those with x^2 + y^2 <= exact_sq stay
    exact and the rest are thinned to the first (in scan order) of each ``cell`` square
    (``dwa_numpy.thin_points``): distances to a surface sampled every ``cell`` metres change by
    about cell^2 / (8 d), under a millimetre at the robot radius for 5 cm, while the point count
    drops several-fold. Returns the kept hits' nearest (x, y, squared range; squared range
    inf when none is kept), and the checked hits split into those outside the margin and
    those inside it (x^2 + y^2 < margin_sq).
    """
    n = pts.shape[0]
    r2 = np.empty(n)
    for i in range(n):
        r2[i] = pts[i, 0] * pts[i, 0] + pts[i, 1] * pts[i, 1]
    near_x = near_y = 0.0
    near_r2 = np.inf
    checked = np.empty((n, 2))
    m = 0
    for i in range(n):  # the exact ones first, as np.vstack([near[close], thin(near[~close])])
        if r2[i] <= reach_sq:
            if r2[i] < near_r2:  # np.argmin: the first of equal minima
                near_x, near_y, near_r2 = pts[i, 0], pts[i, 1], r2[i]
            if r2[i] <= exact_sq:
                checked[m] = pts[i]
                m += 1
    seen = set()
    for i in range(n):
        if r2[i] <= reach_sq and not r2[i] <= exact_sq:
            key = cell_key(pts[i, 0], pts[i, 1], cell)
            if key not in seen:
                seen.add(key)
                checked[m] = pts[i]
                m += 1
    inside = np.empty(m, np.bool_)
    n_in = 0
    for i in range(m):
        inside[i] = checked[i, 0] * checked[i, 0] + checked[i, 1] * checked[i, 1] < margin_sq
        n_in += inside[i]
    outside_pts, inside_pts = np.empty((m - n_in, 2)), np.empty((n_in, 2))
    a = b = 0
    for i in range(m):
        if inside[i]:
            inside_pts[b] = checked[i]
            b += 1
        else:
            outside_pts[a] = checked[i]
            a += 1
    return near_x, near_y, near_r2, outside_pts, inside_pts


@njit(cache=True)
def to_robot(xy: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """``geometry.to_robot_frame`` for (N, 2) points."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    out = np.empty((xy.shape[0], 2))
    for i in range(xy.shape[0]):
        d0, d1 = xy[i, 0] - pose[0], xy[i, 1] - pose[1]
        out[i, 0], out[i, 1] = c * d0 + s * d1, -s * d0 + c * d1
    return out


@njit(cache=True)
def stop_arcs(v: np.ndarray, w: np.ndarray, dt: float, acc_v: float, acc_w: float, gx: float, gy: float):
    """Where each arc's robot stops after one step at (v, w) and full braking, and the subgoal
    (gx, gy, robot frame) from there (``dwa_numpy`` lines ``t_stop`` .. ``goal_dist``).

    Returns xs, ys, th_stop, and the subgoal's offset (dx, dy) and distance from (xs, ys)."""
    n = v.shape[0]
    xs, ys, th, dx, dy, dist = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        t_stop = dt + abs(v[i]) / (2.0 * acc_v)
        xs[i], ys[i] = arc_end(v[i], w[i], t_stop)
        sign = 1.0 if w[i] > 0 else (-1.0 if w[i] < 0 else (0.0 if w[i] == 0 else w[i]))
        th[i] = w[i] * dt + sign * w[i] * w[i] / (2.0 * acc_w)
        dx[i], dy[i] = gx - xs[i], gy - ys[i]
        dist[i] = math.sqrt(dx[i] * dx[i] + dy[i] * dy[i])
    return xs, ys, th, dx, dy, dist


@njit(cache=True)
def admissible_arcs(v: np.ndarray, contact: np.ndarray, dt: float, acc_v: float) -> np.ndarray:
    """Fox et al.'s admissible velocities: contact >= |v| dt + v^2 / (2 acc_v)."""
    ok = np.empty(v.shape[0], np.bool_)
    for i in range(v.shape[0]):
        ok[i] = contact[i] >= abs(v[i]) * dt + v[i] * v[i] / (2.0 * acc_v)
    return ok


@njit(cache=True)
def best_arc(v, w, x, y, xs, ys, th_stop, heading, goal_dist, gx, gy, plan_length, plan_r, dmin, d_end, admissible,
             radius, reach, span, forward_point_distance, w_heading, w_goal, w_path, w_clearance, w_speed) -> int:
    """The index of the cheapest admissible arc (``dwa_numpy`` lines ``plan_r`` .. ``best``).

    ``heading`` is the heading cost, already scaled; ``plan_length`` the local plan's length."""
    n = v.shape[0]
    end, nose = np.empty((n, 2)), np.empty((n, 2))
    for i in range(n):
        ahead = _min(forward_point_distance, goal_dist[i])
        end[i, 0], end[i, 1] = x[i], y[i]
        nose[i, 0], nose[i, 1] = xs[i] + ahead * math.cos(th_stop[i]), ys[i] + ahead * math.sin(th_stop[i])
    d_plan, along = project_on_polyline(end, plan_r)
    d_nose = project_on_polyline(nose, plan_r)[0]
    best, best_cost = -1, np.inf
    for i in range(n):
        path = 0.5 * (d_plan[i] + d_nose[i])
        free = 0.5 * (_min(_max(dmin[i] - radius, 0.0), span) + _min(_max(d_end[i] - radius, 0.0), span))
        ex, ey = gx - x[i], gy - y[i]
        near_goal = _min(math.sqrt(ex * ex + ey * ey) / reach, 1.0)
        cost = (w_heading * heading[i]
                + w_goal * (plan_length - along[i]) / reach
                + w_path * path / reach
                + w_clearance * (1.0 - free / span) * near_goal
                + w_speed * (1.0 - math.hypot(x[i], y[i]) / reach))
        if not admissible[i]:
            cost = np.inf
        if cost != cost:  # np.argmin: the first nan
            return i
        if best < 0 or cost < best_cost:
            best, best_cost = i, cost
    return best
