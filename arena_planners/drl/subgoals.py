"""The intermediate planner for many training worlds at once (spatial horizon, batched).

The same rule as ``arena_waypoint.waypoint.WaypointGenerator`` in ``spatial_horizon`` mode (the
paper's Algorithm 1 and its replan reasons), with the state of every world in arrays and the
geometry in one compiled call, because calling the per-robot generator for 64 worlds every
control step would cost more than the simulator itself. test_drl_env.py checks that it gives the
generator's subgoals and replan decisions step for step. Why the two forms are not merged yet is
in ``arena_waypoint/waypoint.py``'s docstring. Global plans come from the A* planner
(``arena_planners.astar``) with the observation's scan marked in, as at deployment.

Per observation t_k: ``reasons = needs_plan(pose, stamp)`` (codes into ``REASONS``), plan and
``set_plan(i, path, stamp)`` (or ``plan_failed(i, stamp)`` on a PlanningError) for the worlds
that asked, then ``update(pose, stamp) -> subgoals``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from arena_sim.errors import ConfigError
from arena_waypoint.waypoint import WaypointParams, closest_on_path

REASONS = ("none", "initial", "no_intersection", "off_course", "stuck")
NONE, INITIAL, NO_INTERSECTION, OFF_COURSE, STUCK = range(5)


@njit(cache=True)
def _horizon(pts, npts, arc, goal, p, r, ratio, sub, found, dist_path):
    """Closest point and spatial-horizon subgoal of every world holding a plan.

    pts (n, P, 2) padded paths with npts[i] >= 2 vertices (0: no plan), arc (n, P) arc length at
    each vertex. Writes ``sub`` (n, 2) (the horizon subgoal, or d_ahead further along the path
    when the horizon misses it), ``found`` (n,) (whether Algorithm 1 found one) and ``dist_path``.
    """
    for i in range(pts.shape[0]):
        m = npts[i]
        px = p[i, 0]
        py = p[i, 1]
        if m == 0:
            sub[i, 0] = goal[i, 0]
            sub[i, 1] = goal[i, 1]
            found[i] = False
            dist_path[i] = 0.0
            continue
        dist_path[i], _, _, s0 = closest_on_path(pts[i], m, arc[i], px, py)
        length = arc[i, m - 1]
        gx = goal[i, 0] - px
        gy = goal[i, 1] - py
        if math.sqrt(gx * gx + gy * gy) <= r:
            sub[i, 0] = goal[i, 0]
            sub[i, 1] = goal[i, 1]
            found[i] = True
            continue
        # Intersections of the circle R(p, r) with the path ahead: the one farthest along it.
        best_arc = -math.inf
        for k in range(m - 1):
            ax = pts[i, k, 0]
            ay = pts[i, k, 1]
            dx = pts[i, k + 1, 0] - ax
            dy = pts[i, k + 1, 1] - ay
            fx = ax - px
            fy = ay - py
            a = dx * dx + dy * dy
            b = 2.0 * (fx * dx + fy * dy)
            c = fx * fx + fy * fy - r * r
            disc = b * b - 4.0 * a * c
            if a <= 0.0 or disc < 0.0:
                continue
            root = math.sqrt(disc)
            seg = math.sqrt(a)
            for sign in (-1.0, 1.0):
                t = (-b + sign * root) / (2.0 * a)
                if t < 0.0 or t > 1.0:
                    continue
                s = arc[i, k] + t * seg
                if s >= s0 and s <= s0 + ratio * r and s > best_arc:
                    best_arc = s
                    sub[i, 0] = ax + t * dx
                    sub[i, 1] = ay + t * dy
        if best_arc > -math.inf:
            found[i] = True
            continue
        ex = pts[i, m - 1, 0] - px
        ey = pts[i, m - 1, 1] - py
        if math.sqrt(ex * ex + ey * ey) <= r:
            sub[i, 0] = pts[i, m - 1, 0]
            sub[i, 1] = pts[i, m - 1, 1]
            found[i] = True
            continue
        found[i] = False
        # No intersection: the point d_ahead further along the path.
        s1 = min(s0 + r, length)
        k = 0
        while k < m - 2 and arc[i, k + 1] <= s1:
            k += 1
        seg = arc[i, k + 1] - arc[i, k]
        t = 0.0 if seg == 0.0 else (s1 - arc[i, k]) / seg
        t = min(max(t, 0.0), 1.0)
        sub[i, 0] = pts[i, k, 0] + t * (pts[i, k + 1, 0] - pts[i, k, 0])
        sub[i, 1] = pts[i, k, 1] + t * (pts[i, k + 1, 1] - pts[i, k, 1])


@njit(cache=True)
def _observe_kernel(p, stamp, mask, stuck_distance, anchor, anchor_stamp, has_anchor, last_xy, seen):
    """Move the stuck anchor of every world in ``mask`` that has moved ``stuck_distance`` from it
    (or has none, or whose clock went back) to its position ``p``; remember ``p`` as last seen."""
    for i in range(p.shape[0]):
        if not mask[i]:
            continue
        dx = p[i, 0] - anchor[i, 0]
        dy = p[i, 1] - anchor[i, 1]
        if not has_anchor[i] or stamp[i] < anchor_stamp[i] or math.sqrt(dx * dx + dy * dy) >= stuck_distance:
            anchor[i, 0] = p[i, 0]
            anchor[i, 1] = p[i, 1]
            anchor_stamp[i] = stamp[i]
        has_anchor[i] = True
        last_xy[i, 0] = p[i, 0]
        last_xy[i, 1] = p[i, 1]
        seen[i] = True


@njit(cache=True)
def _reasons(npts, stamp, mask, anchor_stamp, dist_path, found, retry_after, t_lim_ns, off_course, reason):
    """Replan reason of every world, by priority INITIAL, NO_INTERSECTION, OFF_COURSE, STUCK (as
    WaypointGenerator.needs_plan); NONE outside ``mask`` and while a failed plan's retry time has
    not come. Clears a retry time that has come."""
    for i in range(npts.shape[0]):
        r = NONE
        if npts[i] == 0:
            r = INITIAL
        elif not found[i]:
            r = NO_INTERSECTION
        elif dist_path[i] > off_course:
            r = OFF_COURSE
        elif stamp[i] - anchor_stamp[i] >= t_lim_ns:
            r = STUCK
        if retry_after[i] >= 0:
            if stamp[i] < retry_after[i]:
                r = NONE
            elif mask[i]:
                retry_after[i] = -1
        if not mask[i]:
            r = NONE
        reason[i] = r


class BatchedWaypoints:
    """Spatial-horizon subgoals and replan decisions for ``n`` worlds (map frame, m; stamps int ns)."""

    def __init__(self, n: int, params: WaypointParams | None = None, max_points: int = 64):
        self.params = params if params is not None else WaypointParams()
        if self.params.mode != "spatial_horizon":
            raise ConfigError(f"waypoint mode '{self.params.mode}': training supports spatial_horizon only")
        self.n = int(n)
        self.t_lim_ns = int(round(self.params.t_lim * 1e9))
        self.pts = np.zeros((n, max_points, 2))
        self.arc = np.zeros((n, max_points))
        self.npts = np.zeros(n, dtype=np.int64)
        self.goal = np.zeros((n, 2))
        self.anchor = np.zeros((n, 2))
        self.anchor_stamp = np.zeros(n, dtype=np.int64)
        self.has_anchor = np.zeros(n, dtype=bool)
        self.retry_after = np.full(n, -1, dtype=np.int64)  # after a failed plan: no request before (-1: none)
        self.last_xy = np.zeros((n, 2))
        self.seen = np.zeros(n, dtype=bool)
        self._sub = np.zeros((n, 2))
        self._found = np.zeros(n, dtype=bool)
        self._dist = np.zeros(n)

    def reset(self, i: int, goal_xy) -> None:
        """World i starts an episode towards ``goal_xy``: no plan, no stuck anchor."""
        self.goal[i] = np.asarray(goal_xy, dtype=float)[:2]
        self.npts[i] = 0
        self.has_anchor[i] = False
        self.seen[i] = False
        self.retry_after[i] = -1

    def set_plan(self, i: int, path, stamp_ns: int) -> None:
        """World i holds ``path`` ((N, 2) m) from now; the stuck timer restarts at ``stamp_ns``."""
        pts = np.asarray(path, dtype=np.float64)
        if len(pts) == 1:
            pts = np.vstack([pts, pts])
        if len(pts) > self.pts.shape[1]:
            grow = max(len(pts), 2 * self.pts.shape[1])
            self.pts = np.concatenate([self.pts, np.zeros((self.n, grow - self.pts.shape[1], 2))], axis=1)
            self.arc = np.concatenate([self.arc, np.zeros((self.n, grow - self.arc.shape[1]))], axis=1)
        m = len(pts)
        self.pts[i, :m] = pts
        self.arc[i, 0] = 0.0
        self.arc[i, 1:m] = np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))
        self.npts[i] = m
        # The stuck anchor restarts where the robot was last seen (the needs_plan of this stamp).
        self.anchor[i] = self.last_xy[i] if self.seen[i] else pts[0]
        self.has_anchor[i] = True
        self.anchor_stamp[i] = int(stamp_ns)
        self.retry_after[i] = -1

    def plan_failed(self, i: int, stamp_ns: int) -> None:
        """World i's plan asked for at ``stamp_ns`` failed: keep the old plan (if any), ask
        again no earlier than t_lim later (as WaypointGenerator.plan_failed)."""
        self.retry_after[i] = int(stamp_ns) + self.t_lim_ns

    def _observe(self, pose: np.ndarray, stamp: np.ndarray, mask: np.ndarray) -> np.ndarray:
        p = np.ascontiguousarray(np.asarray(pose, dtype=np.float64)[:, :2])
        _observe_kernel(p, stamp, mask, self.params.stuck_distance, self.anchor, self.anchor_stamp,
                        self.has_anchor, self.last_xy, self.seen)
        return p

    def _compute(self, p: np.ndarray) -> None:
        _horizon(self.pts, self.npts, self.arc, self.goal, np.ascontiguousarray(p), self.params.d_ahead,
                 self.params.max_arc_ratio, self._sub, self._found, self._dist)

    def needs_plan(self, pose: np.ndarray, stamp: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(n,) reason codes (``REASONS``; 0 = no replan needed), as WaypointGenerator.needs_plan,
        for the worlds in ``mask`` (default all; the others get 0 and keep their state)."""
        stamp = np.asarray(stamp, dtype=np.int64)
        mask = np.ones(self.n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        p = self._observe(pose, stamp, mask)
        self._compute(p)
        reason = np.empty(self.n, dtype=np.int64)
        _reasons(self.npts, stamp, mask, self.anchor_stamp, self._dist, self._found, self.retry_after,
                 self.t_lim_ns, self.params.off_course_distance, reason)
        return reason

    def update(self, pose: np.ndarray, stamp: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(n, 2) subgoals, as WaypointGenerator.update (the goal for worlds without a plan);
        only the rows in ``mask`` are meaningful."""
        mask = np.ones(self.n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        p = self._observe(pose, np.asarray(stamp, dtype=np.int64), mask)
        self._compute(p)
        return self._sub.copy()
