"""DWA's scoring as vectorised numpy: the reference for the compiled loops ``DWAPlanner.compute``
runs (arena_planners/dwa_compiled.py), and the numpy forms of ``geometry.resample_polyline`` and
``geometry.scan_points_robot``.

This is ``DWAPlanner.compute`` as it was before it was compiled (commit c58c768). test_local_dwa
holds the two to the same command on recorded and random observations, and
bench/dwa_kernels.py times one against the other. Read it for what DWA computes; the compiled
file spells the same arithmetic out as loops.
"""
from __future__ import annotations

import numpy as np

from arena_planners import dwa
from arena_planners.geometry import project_on_polyline, to_robot_frame
from arena_sim.robot import command_window
from arena_sim.types import Observation


def resample_polyline(line: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` metres along ``line`` (N, 2), both ends kept (numpy form)."""
    line = np.asarray(line, float).reshape(-1, 2)
    if len(line) < 2:
        return line
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    if s[-1] <= spacing:
        return line[[0, -1]]
    q = np.linspace(0.0, s[-1], int(np.ceil(s[-1] / spacing)) + 1)
    return np.stack([np.interp(q, s, line[:, 0]), np.interp(q, s, line[:, 1])], axis=1)


def scan_points_robot(obs: Observation) -> np.ndarray:
    """Finite scan hits within the range limits, in the robot frame (M, 2) (numpy form)."""
    r = obs.scan.astype(np.float64)
    ang = obs.angle_min + obs.angle_increment * np.arange(r.size)
    ok = np.isfinite(r) & (r <= obs.range_max) & (r >= obs.range_min)
    return np.stack([r[ok] * np.cos(ang[ok]), r[ok] * np.sin(ang[ok])], axis=1)


def thin_points(pts: np.ndarray, cell: float) -> np.ndarray:
    """One point per ``cell``-sized square (the first in scan order)."""
    if len(pts) < 2:
        return pts
    key = np.floor(pts / cell).astype(np.int64)
    _, first = np.unique(key[:, 0] * 1_000_003 + key[:, 1], return_index=True)
    return pts[np.sort(first)]


def samples(lo: float, hi: float, n: int) -> np.ndarray:
    """n evenly spaced values in [lo, hi], plus 0 when it lies inside (straight arcs, stopping)."""
    s = np.linspace(lo, hi, n)
    if lo < 0.0 < hi:
        s = np.union1d(s, [0.0])
    return s


def local_plan(obs: Observation) -> np.ndarray:
    """The local plan resampled every PLAN_SPACING metres, ending at the subgoal (map frame)."""
    plan = obs.local_plan if obs.local_plan is not None and len(obs.local_plan) else obs.pose[None, :2]
    plan = np.asarray(plan, float).reshape(-1, 2)
    if np.linalg.norm(plan[-1] - obs.subgoal) > 1e-6:
        plan = np.vstack([plan, obs.subgoal])
    return resample_polyline(plan, dwa.PLAN_SPACING)


def compute(planner: dwa.DWAPlanner, obs: Observation) -> tuple[float, float]:
    """``planner``'s command for ``obs``, computed with numpy (the planner's own ``compute`` runs
    the compiled loops)."""
    p, robot = planner.params, planner.robot
    v_lo, v_hi, w_lo, w_hi = command_window(float(obs.velocity[0]), float(obs.velocity[1]), planner._lim)
    vs, ws = samples(v_lo, v_hi, p.v_samples), samples(w_lo, w_hi, p.w_samples)
    v, w = np.repeat(vs, len(ws)), np.tile(ws, len(vs))  # the (v, w) grid, v-major
    x, y, th = dwa.arc_ends(v, w, p.sim_time)

    pts = scan_points_robot(obs)
    margin = planner.keep_out
    cap = margin + p.clearance_max
    r2 = np.einsum("ij,ij->i", pts, pts)
    keep = r2 <= (float(np.max(np.abs(v))) * p.sim_time + cap) ** 2
    near, r2 = pts[keep], r2[keep]
    dmin = d_end = np.full(v.shape, cap)
    contact = np.full(v.shape, np.inf)
    d_now, near_bearing = cap, 0.0
    admissible = np.ones(v.shape, bool)
    if len(near):
        i_near = int(np.argmin(r2))
        d_now = min(float(np.sqrt(r2[i_near])), cap)
        near_bearing = float(np.arctan2(near[i_near, 1], near[i_near, 0]))
        close = r2 <= (margin + dwa.EXACT_RANGE) ** 2
        thin = np.vstack([near[close], thin_points(near[~close], dwa.THIN_CELL)])
        inside = np.einsum("ij,ij->i", thin, thin) < margin * margin
        dmin, d_end, contact = dwa.arc_geometry(v, w, p.sim_time, thin[~inside], margin)
        if inside.any():
            d_in, e_in, _ = dwa.arc_geometry(v, w, p.sim_time, thin[inside], margin)
            threshold = min(max(d_now - dwa.ESCAPE_SLACK, robot.radius + 0.5 * dwa.ESCAPE_SLACK), d_now - 1e-9)
            admissible &= d_in >= threshold
            dmin, d_end = np.minimum(dmin, d_in), np.minimum(d_end, e_in)
        dmin, d_end = np.minimum(dmin, cap), np.minimum(d_end, cap)
    stop = np.abs(v) * robot.control_dt + v * v / (2.0 * robot.acc_v)
    admissible &= contact >= stop
    if not admissible.any():
        best = np.lexsort((np.abs(v), -np.round(dmin, 6)))[0]
        return float(v[best]), float(w[best])
    if not (admissible & (v > 1e-9)).any():
        return planner._turn_away(obs, v, w, admissible, near_bearing)

    dt = robot.control_dt
    t_stop = dt + np.abs(v) / (2.0 * robot.acc_v)
    xs, ys, _ = dwa.arc_ends(v, w, t_stop)
    th_stop = w * dt + np.sign(w) * w * w / (2.0 * robot.acc_w)
    goal = to_robot_frame(obs.subgoal, obs.pose)
    to_goal = goal[None, :] - np.stack([xs, ys], 1)
    goal_dist = np.linalg.norm(to_goal, axis=1)
    bearing = np.arctan2(to_goal[:, 1], to_goal[:, 0]) - th_stop
    heading = np.abs(np.arctan2(np.sin(bearing), np.cos(bearing))) / np.pi
    heading *= np.minimum(goal_dist / planner._reach, 1.0)
    plan = local_plan(obs)
    plan_r = to_robot_frame(plan, obs.pose)
    end = np.stack([x, y], 1)
    d_plan, along = project_on_polyline(end, plan_r)
    to_go = np.sum(np.linalg.norm(np.diff(plan, axis=0), axis=1)) - along
    ahead = np.minimum(p.forward_point_distance, goal_dist)
    nose = np.stack([xs + ahead * np.cos(th_stop), ys + ahead * np.sin(th_stop)], 1)
    path = 0.5 * (d_plan + project_on_polyline(nose, plan_r)[0])
    span = p.safety_margin + p.clearance_max
    free = 0.5 * (np.clip(dmin - robot.radius, 0.0, span) + np.clip(d_end - robot.radius, 0.0, span))
    near_goal = np.minimum(np.linalg.norm(goal[None, :] - end, axis=1) / planner._reach, 1.0)
    cost = (p.weight_heading * heading
            + p.weight_goal * to_go / planner._reach
            + p.weight_path * path / planner._reach
            + p.weight_clearance * (1.0 - free / span) * near_goal
            + p.weight_speed * (1.0 - np.hypot(x, y) / planner._reach))
    cost[~admissible] = np.inf
    best = int(np.argmin(cost))
    return float(v[best]), float(w[best])
