"""Dynamic Window Approach (Fox, Burgard, Thrun 1997) on the lidar scan.

Each call: the dynamic window is the set of (v, w) reachable from the current velocity
within one control step under the acceleration limits of params/robot.yaml, intersected with
the velocity limits. A grid of (v, w) samples in that window is forward-simulated as
constant-velocity arcs over ``sim_time``; each arc is scored on

- heading: angle between the heading and the bearing to the subgoal, at the pose where the
  robot stops after one step at (v, w) and full braking (as Fox et al. evaluate it),
- goal: distance still to go along the local plan (which ends at the subgoal) from the arc's end,
- path: distance from the arc's end (and from a point ahead of the stop pose) to the local plan,
- clearance: distance of the robot disc to the nearest scan point, over the whole swept arc
  (computed exactly for the continuous arc, not at sampled points) and at the arc's end,
- speed: how far the arc's displacement falls short of v_max * sim_time (its ground speed;
  plain v would reward tight loops, which w_max = 2.7 rad/s over 2 s makes possible),

and the cheapest admissible arc's (v, w) is the command. An arc is admissible when the robot
can brake to a stop before it comes within ``safety_margin`` of a scan hit (Fox et al.'s
admissible velocities, with the exact arc length to first contact). Inside
the margin already (an infeasible start) the robot may come at most ESCAPE_SLACK closer to
the hits there, and when no arc moving forward is admissible it turns on the spot towards
open space. The clearance cost fades within reach of the subgoal. Everything is computed in the
robot frame (x forward), vectorised over samples; the planner sees only the scan, never the map.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from arena_planners import dwa_compiled as fast
from arena_planners.base import LocalPlanner, register
from arena_planners.geometry import resample_polyline, scan_points_robot, segment_lengths, to_robot_frame
from arena_sim.params import param
from arena_sim.robot import command_window, limits_array
from arena_sim.types import Observation

PLAN_SPACING = 0.1  # [m] resolution of the local plan for the path and goal costs
THIN_CELL = 0.08  # [m] scan hits are thinned to one per cell of this size for the clearance ...
EXACT_RANGE = 0.3  # [m] ... except those within radius + margin + this of the robot
ESCAPE_SLACK = 0.02  # [m] how much closer an arc may get while the robot is inside the margin
ESCAPE_OVERTURN = 0.3  # [rad] turn past abeam of the nearest hit before driving out


@dataclass(frozen=True)
class DWAParams:
    v_samples: int = param(9, 2, 101, help="linear velocity samples across the dynamic window")
    w_samples: int = param(15, 3, 201, help="angular velocity samples across the dynamic window")
    sim_time: float = param(2.0, 0.2, 10.0, help="forward-simulation horizon of each arc [s]")
    safety_margin: float = param(0.1, 0.0, 1.0, help="arcs on which the robot cannot stop before coming this close (disc to scan hit) are inadmissible [m]")
    clearance_max: float = param(0.5, 0.01, 5.0, help="clearance beyond the margin at which the clearance cost is zero [m]")
    forward_point_distance: float = param(0.3, 0.0, 5.0, help="the path cost also counts a point this far ahead of the stop pose [m]")
    weight_heading: float = param(0.4, 0.0, 100.0, help="weight of the heading-to-subgoal cost")
    weight_goal: float = param(1.0, 0.0, 100.0, help="weight of the distance-to-go along the local plan")
    weight_path: float = param(0.6, 0.0, 100.0, help="weight of the distance from the local plan")
    weight_clearance: float = param(3.0, 0.0, 100.0, help="weight of the obstacle clearance cost")
    weight_speed: float = param(0.2, 0.0, 100.0, help="weight of the speed cost (prefer arcs that cover ground fast)")


def arc_ends(v: np.ndarray, w: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose (x, y, theta) after ``t`` seconds of constant (v, w) from the origin heading +x."""
    th = w * t
    small = np.abs(w) < 1e-9
    w_safe = np.where(small, 1.0, w)
    x = np.where(small, v * t, v * np.sin(th) / w_safe)
    y = np.where(small, 0.0, v * (1.0 - np.cos(th)) / w_safe)
    return x, y, th


@njit(cache=True, error_model="numpy")
def arc_geometry(v: np.ndarray, w: np.ndarray, t: float, pts: np.ndarray, contact_radius: float):
    """Exact geometry of the robot centre's path under constant (v, w) (S,) for ``t`` seconds
    from the origin heading +x, against points ``pts`` (M, 2) (robot frame, metres).

    Returns three (S,) arrays: the smallest distance from any point to the path, the smallest
    distance from any point to the path's end, and the path length travelled before the centre
    first comes within ``contact_radius`` of a point (inf if it does not within ``t``; points
    already that close at the start are the caller's to handle).

    A point whose angle about the arc's centre lies inside the swept angle is |dist to centre
    - |R|| from the arc, and any point is at most as far as the arc's ends. The path enters a
    point's contact disc at the swept angle (its angle) - (the half-angle from the law of
    cosines). Compiled loops over (arc, point) with the expressions of the vectorised numpy
    formulation it replaced (bench/dwa_kernels.py keeps that one as its baseline); numpy's
    error model, so a degenerate arc gives inf or nan (never a hit), not an exception.
    """
    m = contact_radius
    n_arcs, n_pts = v.shape[0], pts.shape[0]
    clear, d_end, contact = np.full(n_arcs, np.inf), np.full(n_arcs, np.inf), np.full(n_arcs, np.inf)
    if n_pts == 0:
        return clear, d_end, contact
    # min(sqrt(a), sqrt(b)) == sqrt(min(a, b)) exactly (sqrt is correctly rounded, so monotone):
    # the minima are taken over squares and rooted once.
    d_start = np.inf
    for j in range(n_pts):
        d_start = min(d_start, pts[j, 0] * pts[j, 0] + pts[j, 1] * pts[j, 1])
    d_start = math.sqrt(d_start)
    for i in range(n_arcs):
        vi, wi = v[i], w[i]
        straight = abs(wi) < 1e-9
        x1, y1 = fast.arc_end(vi, wi, t)
        de = np.inf
        for j in range(n_pts):
            ex, ey = pts[j, 0] - x1, pts[j, 1] - y1
            de = min(de, ex * ex + ey * ey)
        de = math.sqrt(de)
        d_end[i] = de
        near, first = min(de, d_start), np.inf
        if straight:  # the segment 0 -> L along +x (mirrored when driving backwards)
            sgn, length = (-1.0 if vi < 0 else 1.0), abs(vi) * t
            near = np.inf
            for j in range(n_pts):
                qx, py = pts[j, 0] * sgn, pts[j, 1]
                dx = qx - min(max(qx, 0.0), length)
                near = min(near, dx * dx + py * py)
                chord = m * m - py * py
                if chord >= 0.0:  # else the line misses the disc (the numpy form's nan)
                    s_in = qx - math.sqrt(chord)
                    if 0.0 <= s_in <= length:
                        first = min(first, s_in)
            near = math.sqrt(near)
        else:
            r = vi / wi  # signed turning radius; centre (0, r); angle about it grows at rate w
            rho = abs(r)
            a0 = -0.5 * np.pi if r >= 0 else 0.5 * np.pi
            sgn, sweep = (1.0 if wi > 0 else -1.0), abs(wi) * t
            for j in range(n_pts):
                px, dy = pts[j, 0], pts[j, 1] - r
                rc = math.sqrt(px * px + dy * dy)
                ring = abs(rc - rho)  # distance to the full circle of the path
                meets = ring < m and rho > 1e-9
                if ring >= near and not meets:
                    continue  # can change neither result: skip the angles
                delta = (math.atan2(dy, px) - a0) * sgn  # swept angle at the point, in (-3pi/2, 3pi/2)
                if delta < 0:
                    delta += 2 * np.pi
                if delta <= sweep:
                    near = min(near, ring)
                if meets:
                    cos_gamma = min(max((rho * rho + rc * rc - m * m) / (2 * rho * rc), -1.0), 1.0)
                    phi = delta - math.acos(cos_gamma)
                    if phi < 0:
                        phi += 2 * np.pi
                    if phi <= sweep:
                        first = min(first, rho * phi)
        clear[i], contact[i] = near, first
    return clear, d_end, contact


@register("dwa")
class DWAPlanner(LocalPlanner):
    """Sampling-based DWA; see the module docstring. Commands stay inside the dynamic window."""

    margin_param = "safety_margin"  # keep_out = robot radius + this
    Params = DWAParams

    def __init__(self, robot, params=None):
        super().__init__(robot, params)
        self._lim = limits_array(robot)
        self._reach = max(robot.v_max * self.params.sim_time, 1e-3)

    def compute(self, obs: Observation) -> tuple[float, float]:
        # Compiled loops (dwa_compiled), bit for bit the numpy formulation in dwa_numpy.
        p, robot = self.params, self.robot
        v_lo, v_hi, w_lo, w_hi = command_window(float(obs.velocity[0]), float(obs.velocity[1]), self._lim)
        v, w = fast.velocity_grid(v_lo, v_hi, p.v_samples, w_lo, w_hi, p.w_samples)  # the (v, w) grid, v-major

        # Clearances are capped where they stop mattering (radius + margin + clearance_max);
        # hits farther than any arc can come within that cap are dropped first. Far hits are
        # thinned (cost), near ones kept exact: a thinned corner can be off by a cell, which
        # matters only where contact is close.
        pts = scan_points_robot(obs)
        margin = self.keep_out
        cap = margin + p.clearance_max
        reach_sq = (float(np.max(np.abs(v))) * p.sim_time + cap) ** 2
        near_x, near_y, near_r2, outside, inside = fast.split_hits(pts, reach_sq, (margin + EXACT_RANGE) ** 2,
                                                                   margin * margin, THIN_CELL)
        dmin = d_end = np.full(v.shape, cap)
        contact = np.full(v.shape, np.inf)
        d_now, near_bearing = cap, 0.0
        admissible = np.ones(v.shape, bool)
        if near_r2 < np.inf:
            d_now = min(float(np.sqrt(near_r2)), cap)
            near_bearing = float(np.arctan2(near_y, near_x))
            dmin, d_end, contact = arc_geometry(v, w, p.sim_time, outside, margin)
            if len(inside):
                # Inside the margin already (infeasible start): arcs may get at most ESCAPE_SLACK
                # closer to those hits (never nearer contact than ESCAPE_SLACK / 2), so the
                # robot can drive out; already in contact, they may not get closer at all.
                d_in, e_in, _ = arc_geometry(v, w, p.sim_time, inside, margin)
                threshold = min(max(d_now - ESCAPE_SLACK, robot.radius + 0.5 * ESCAPE_SLACK), d_now - 1e-9)
                admissible &= d_in >= threshold
                dmin, d_end = np.minimum(dmin, d_in), np.minimum(d_end, e_in)
            dmin, d_end = np.minimum(dmin, cap), np.minimum(d_end, cap)
        # Fox et al.'s admissible velocities: the robot must be able to stop before it comes
        # within the margin of a hit, after this control step at the commanded speed.
        admissible &= fast.admissible_arcs(v, contact, robot.control_dt, robot.acc_v)
        if not admissible.any():
            # Nothing is admissible: brake as hard as the window allows, keeping most clearance.
            best = np.lexsort((np.abs(v), -np.round(dmin, 6)))[0]
            return float(v[best]), float(w[best])
        if not (admissible & (v > 1e-9)).any():
            return self._turn_away(obs, v, w, admissible, near_bearing)

        # Heading is judged at the pose where the robot would stop after one control step at
        # (v, w) and full braking (Fox et al.), not at the arc's end: over sim_time, a fast
        # turn sweeps past a full circle and its end heading would be an alias.
        goal = fast.to_robot(np.asarray(obs.subgoal, float).reshape(1, 2), obs.pose)[0]
        xs, ys, th_stop, to_gx, to_gy, goal_dist = fast.stop_arcs(v, w, robot.control_dt, robot.acc_v, robot.acc_w,
                                                                  goal[0], goal[1])
        bearing = np.arctan2(to_gy, to_gx) - th_stop  # numpy's arctan2 (see dwa_compiled)
        heading = np.abs(np.arctan2(np.sin(bearing), np.cos(bearing))) / np.pi
        heading *= np.minimum(goal_dist / self._reach, 1.0)  # the bearing is meaningless at the goal
        # Goal cost: the distance still to go along the local plan (ending at the subgoal) from
        # the arc end's foot on it, not the straight line that would pull through walls.
        # Path cost: the arc end's distance to the local plan, averaged with that of a point
        # ahead of the stop pose (as Nav2's DWB aligns to the path), so turning on the spot
        # towards the plan scores better than staying put; the point draws in near the subgoal.
        # The clearance cost keeps its slope inside the margin, and the arc end's clearance
        # counts too, so arcs leading out of the margin win there; it fades within reach of
        # the subgoal, which would stay out of reach next to a wall otherwise (admissibility
        # still keeps the margin).
        plan = self._plan(obs)
        x, y = fast.arc_end_points(v, w, p.sim_time)
        best = fast.best_arc(v, w, x, y, xs, ys, th_stop, heading, goal_dist, goal[0], goal[1],
                             float(np.sum(segment_lengths(plan))),  # numpy's pairwise sum
                             fast.to_robot(plan, obs.pose), dmin, d_end, admissible, robot.radius, self._reach,
                             p.safety_margin + p.clearance_max, p.forward_point_distance, p.weight_heading,
                             p.weight_goal, p.weight_path, p.weight_clearance, p.weight_speed)
        return float(v[best]), float(w[best])

    @staticmethod
    def _plan(obs: Observation) -> np.ndarray:
        """The local plan resampled every PLAN_SPACING metres, ending at the subgoal (map frame)."""
        plan = obs.local_plan if obs.local_plan is not None and len(obs.local_plan) else obs.pose[None, :2]
        plan = np.asarray(plan, float).reshape(-1, 2)
        if np.linalg.norm(plan[-1] - obs.subgoal) > 1e-6:
            plan = np.vstack([plan, obs.subgoal])
        return resample_polyline(plan, PLAN_SPACING)

    def _turn_away(self, obs, v, w, admissible, near_bearing) -> tuple[float, float]:
        """Recovery when no admissible arc moves forward (blocked at, or inside, the margin).

        Every arc starts tangent to the heading, so the robot turns on the spot until the
        nearest hit lies abeam (plus ESCAPE_OVERTURN), away from it, towards the side of the
        local plan when it is dead ahead; the turn rate follows a braking profile so it stops
        near that heading. Greedy arc scoring alone would keep facing the subgoal and freeze.
        """
        if abs(near_bearing) > 0.1:
            side = -np.sign(near_bearing)
        else:
            rel = to_robot_frame(self._plan(obs), obs.pose)
            far = np.linalg.norm(rel, axis=1) > 0.3
            side = 1.0 if rel[np.argmax(far) if far.any() else -1, 1] >= 0 else -1.0
        turn = near_bearing + side * (0.5 * np.pi + ESCAPE_OVERTURN)  # heading change [rad]
        # Half the limits: the arc scoring takes over as soon as an arc opens and must be able
        # to stop the turn within a few steps.
        w_des = np.sign(turn) * min(0.5 * self.robot.w_max, np.sqrt(self.robot.acc_w * abs(turn)))
        still = admissible & (np.abs(v) <= 1e-9)
        best = int(np.argmin(np.where(still if still.any() else admissible, np.abs(w - w_des), np.inf)))
        return float(v[best]), float(w[best])
