"""The intermediate planner: subgoals for the local planner from the global path.

``spatial_horizon`` is the paper's Algorithm 1: intersect the circle R(p_r, d_ahead) around
the robot with the global path; the subgoal is the intersection nearest the goal along the
path. With no intersection the generator asks for a global replan. It also asks when the
robot is farther than ``off_course_distance`` from the path, and when it has stayed within
``stuck_distance`` of one spot for ``t_lim`` seconds (stuck). A goal within d_ahead is the
subgoal itself.

``subsample`` is the baseline the paper compares against (Gundelring et al.): the path is
sampled every ``subsample_spacing`` metres, the subgoal is the next sample, and it moves on
once the robot comes within ``reach_distance`` of it; no replanning after the first plan.

Step order, per observation t_k (the ROS waypoint node and the headless loop alike)::

    reason = wg.needs_plan(pose, t_k)
    if reason:
        try: wg.set_plan(astar.plan(world, pose[:2], goal, scan_points(t_k)), t_k)
        except PlanningError: wg.plan_failed(t_k)   # keeps the old plan, retries after t_lim
    subgoal, local_plan = wg.update(pose, t_k)

Poses are (x, y[, theta]) in the ``map`` frame [m]; stamps are int nanoseconds (sim time).

The spatial-horizon rule has a second, compiled form for many training worlds at once,
``arena_planners.drl.subgoals.BatchedWaypoints``; ``test_drl_env.py`` keeps the two equal step
for step. Both forms stay for now. This one also does subsample mode and local plans. It could
call the compiled kernel, but the two order their float operations differently (the fallback
point d_ahead along the path divides by a segment's norm here and by a difference of arc lengths
there), so evaluation rows would change in their last digits. The final Table I is extended in
chunks with ``--resume`` on seed 4242 and must not mix two behaviours. Merge the forms once that
table is complete.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from arena_sim.errors import PlanningError
from arena_sim.params import PARAMS_DIR, load_params, param

PARAMS_FILE = PARAMS_DIR / "waypoint.yaml"
PARAMS_NODE = "waypoint_generator"
MODES = ("spatial_horizon", "subsample")
REASONS = ("initial", "no_intersection", "off_course", "stuck")


@dataclass(frozen=True)
class WaypointParams:
    """Intermediate-planner parameters (params/waypoint.yaml, node ``waypoint_generator``)."""

    mode: str = param("spatial_horizon", choices=MODES, help="subgoal rule: the paper's spatial horizon or the subsample baseline")
    d_ahead: float = param(1.55, 0.05, 50.0, help="radius of the spatial horizon R(robot, d_ahead) [m]")
    t_lim: float = param(4.0, 0.1, 3600.0, help="replan when the robot moved less than stuck_distance in this time [s]")
    off_course_distance: float = param(1.0, 0.05, 50.0, help="replan when the robot is farther than this from the path [m]")
    stuck_distance: float = param(0.2, 0.001, 10.0, help="movement below which the robot counts as stuck [m]")
    max_arc_ratio: float = param(2.0, 1.0, 1000.0,
                                 help="only intersections at most max_arc_ratio * d_ahead along the path ahead of "
                                      "the robot count, so a path that leaves and re-enters the horizon (around a "
                                      "thin wall) is not cut; 1000 = the paper's rule unrestricted")
    subsample_spacing: float = param(1.0, 0.05, 50.0, help="subsample mode: spacing of the path samples [m]")
    reach_distance: float = param(0.5, 0.01, 50.0, help="subsample mode: a sample counts as reached within this [m]")

    @classmethod
    def load(cls, path: str | Path = PARAMS_FILE, overrides: dict | None = None) -> "WaypointParams":
        return load_params(cls, path, PARAMS_NODE, overrides)


class _Path:
    """A polyline with its arc length, closest-point and circle-intersection queries."""

    def __init__(self, pts: np.ndarray):
        self.pts = pts
        self.a = pts[:-1]
        self.d = pts[1:] - pts[:-1]
        self.seg_len = np.linalg.norm(self.d, axis=1)
        self.s = np.concatenate([[0.0], np.cumsum(self.seg_len)])  # arc length at each vertex [m]
        self.length = float(self.s[-1])

    def closest(self, p: np.ndarray) -> tuple[float, np.ndarray, float]:
        """(distance [m], closest point, its arc length); ties go to the earliest point."""
        dist, qx, qy, arc = closest_on_path(self.pts, len(self.pts), self.s, float(p[0]), float(p[1]))
        return dist, np.array([qx, qy]), arc

    def circle_hits(self, p: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
        """Intersections of the path with the circle R(p, r): (points (K, 2), arc lengths (K,)),
        in path order (per segment, the entry before the exit)."""
        return _circle_hits(self.a, self.d, self.s, self.seg_len, float(p[0]), float(p[1]), float(r))

    def at(self, s: float) -> np.ndarray:
        """The point at arc length ``s`` (clipped to the path)."""
        s = min(max(s, 0.0), self.length)
        k = int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.seg_len) - 1))
        t = 0.0 if self.seg_len[k] == 0 else (s - self.s[k]) / self.seg_len[k]
        return self.a[k] + min(max(t, 0.0), 1.0) * self.d[k]

    def between(self, s0: float, p0: np.ndarray, s1: float, p1: np.ndarray) -> np.ndarray:
        """The path from point p0 (arc s0) to point p1 (arc s1), either direction, as (N, 2)."""
        lo, hi = min(s0, s1), max(s0, s1)
        inner = self.pts[(self.s > lo) & (self.s < hi)]
        if s1 < s0:
            inner = inner[::-1]
        out = np.vstack([p0, inner, p1])
        keep = np.ones(len(out), dtype=bool)
        keep[1:] = np.any(np.diff(out, axis=0) != 0.0, axis=1)  # drop repeated points
        out = out[keep]
        return out if len(out) >= 2 else np.vstack([out[0], out[0]])


class WaypointGenerator:
    """Subgoal selection and replan decisions (spatial horizon or subsample baseline).

    ``reset(goal_xy)`` at each episode start; then per observation ``needs_plan``,
    ``set_plan`` (or ``plan_failed``) when it asked, and ``update``. ``needs_plan`` returns
    ``"initial"`` when no plan is held, else ``no_intersection``, ``off_course``, ``stuck`` or
    ``None``.
    """

    def __init__(self, params: WaypointParams | None = None):
        self.params = params if params is not None else WaypointParams()
        self._t_lim_ns = int(round(self.params.t_lim * 1e9))
        self.goal: np.ndarray | None = None
        self._clear()

    # --- episode and plan -----------------------------------------------------------------
    def _clear(self) -> None:
        self._path: _Path | None = None
        self._samples: np.ndarray | None = None  # subsample mode: arc lengths of the samples
        self._sample_idx = 0
        self._anchor: np.ndarray | None = None  # stuck check: where the robot last moved to
        self._anchor_stamp = 0
        self._last_xy: np.ndarray | None = None
        self._retry_after: int | None = None  # after a failed plan: no new request before this stamp
        self._memo: tuple | None = None  # _locate's last (path, x, y, answer)

    def reset(self, goal_xy) -> None:
        """Start an episode towards ``goal_xy`` (m, map frame); forgets the plan."""
        goal = np.asarray(goal_xy, dtype=np.float64).reshape(-1)[:2]
        if goal.size != 2 or not np.all(np.isfinite(goal)):
            raise PlanningError(f"goal {goal_xy!r} must be a finite (x, y) position in metres")
        self.goal = goal.copy()
        self._clear()

    @property
    def path(self) -> np.ndarray | None:
        """The global path held (N, 2), or None."""
        return None if self._path is None else self._path.pts

    def set_plan(self, path, stamp_ns: int) -> None:
        """Hold a new global path ((N, 2) m, from the robot to the goal) planned at ``stamp_ns``.

        Raises ``PlanningError`` for an empty or non-finite path; the old plan is kept then.
        The stuck timer restarts: a new plan gets t_lim seconds before it counts as stuck.
        """
        pts = np.asarray(path, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0 or not np.all(np.isfinite(pts)):
            raise PlanningError(f"plan must be a non-empty finite (N, 2) array, got shape {pts.shape}")
        if len(pts) == 1:
            pts = np.vstack([pts, pts])
        self._path = _Path(pts.copy())
        self._anchor = (self._last_xy if self._last_xy is not None else pts[0]).copy()
        self._anchor_stamp = int(stamp_ns)
        self._retry_after = None
        if self.params.mode == "subsample":
            L, step = self._path.length, self.params.subsample_spacing
            arcs = np.arange(1, int(np.floor(L / step)) + 1) * step
            if arcs.size == 0 or L - arcs[-1] > 1e-9:
                arcs = np.append(arcs, L)  # the path's end is always the last sample
            self._samples = arcs
            self._sample_idx = 0

    def plan_failed(self, stamp_ns: int) -> None:
        """The plan asked for at ``stamp_ns`` failed (unreachable goal): keep the old plan, if
        any, and ask again no earlier than t_lim seconds later, so an unreachable goal costs
        one global search per t_lim rather than one per control step."""
        self._retry_after = int(stamp_ns) + self._t_lim_ns

    # --- per observation --------------------------------------------------------------------
    def needs_plan(self, pose, stamp_ns: int) -> str | None:
        """Why a global (re)plan is needed at this observation, or None (also while waiting
        out the t_lim back-off after ``plan_failed``)."""
        p = self._observe(pose, stamp_ns)
        if self._retry_after is not None:
            if int(stamp_ns) < self._retry_after:
                return None
            self._retry_after = None
        if self._path is None:
            return "initial"
        if self.params.mode == "subsample":
            return None  # the baseline never replans
        dist, _, _, hit = self._locate(p)
        if hit is None:
            return "no_intersection"
        if dist > self.params.off_course_distance:
            return "off_course"
        if int(stamp_ns) - self._anchor_stamp >= self._t_lim_ns:
            return "stuck"
        return None

    def update(self, pose, stamp_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """``(subgoal (2,), local_plan (N, 2))``: the subgoal and the global path from the
        robot's closest point on it to the subgoal (m, map frame).

        Without a plan (the goal was unreachable so far): the goal and ``[robot, goal]``. When
        the horizon misses the path and no replan came: the point d_ahead further along the
        path from the robot's closest point.
        """
        p = self._observe(pose, stamp_ns)
        if self._path is None:
            return self.goal.copy(), np.vstack([p, self.goal])
        path = self._path
        if self.params.mode == "subsample":
            _, q, s0 = path.closest(p)
            while (self._sample_idx < len(self._samples) - 1
                   and np.linalg.norm(path.at(self._samples[self._sample_idx]) - p) <= self.params.reach_distance):
                self._sample_idx += 1
            s1 = float(self._samples[self._sample_idx])
            sub = path.at(s1)
            return sub, path.between(s0, q, s1, sub)
        _, q, s0, hit = self._locate(p)
        if hit is None:
            s1 = min(s0 + self.params.d_ahead, path.length)
            sub = path.at(s1)
            return sub, path.between(s0, q, s1, sub)
        sub, s1, is_goal = hit
        if is_goal:
            local = path.between(s0, q, path.length, path.pts[-1])
            if np.any(local[-1] != self.goal):
                local = np.vstack([local, self.goal])
            return self.goal.copy(), local
        return sub.copy(), path.between(s0, q, s1, sub)  # a copy: the memo keeps the original

    # --- internals --------------------------------------------------------------------------
    def _observe(self, pose, stamp_ns: int) -> np.ndarray:
        """Robot position from ``pose``; moves the stuck anchor once it moved stuck_distance."""
        if self.goal is None:
            raise RuntimeError("WaypointGenerator: call reset(goal_xy) before needs_plan/update")
        p = np.asarray(pose, dtype=np.float64).reshape(-1)[:2].copy()
        stamp = int(stamp_ns)
        if self._anchor is None or stamp < self._anchor_stamp \
                or np.linalg.norm(p - self._anchor) >= self.params.stuck_distance:
            self._anchor, self._anchor_stamp = p.copy(), stamp
        self._last_xy = p
        return p

    def _locate(self, p: np.ndarray):
        """``(distance, closest point, its arc, horizon hit)`` of position ``p`` on the held path.

        needs_plan and update ask the same of one observation: the answer is kept for the last
        (path, position), so each step computes it once.
        """
        key = (self._path, float(p[0]), float(p[1]))
        if self._memo is None or self._memo[0] is not key[0] or self._memo[1:3] != key[1:]:
            dist, q, s0 = self._path.closest(p)
            self._memo = (*key, (dist, q, s0, self._horizon_subgoal(p, s0)))
        return self._memo[3]

    def _horizon_subgoal(self, p: np.ndarray, s0: float):
        """Algorithm 1 for robot position ``p`` (closest arc ``s0``): ``(subgoal, arc, is_goal)`` or None.

        The goal itself when within d_ahead; else the intersection of R(p, d_ahead) with the
        path ahead of the robot (within max_arc_ratio * d_ahead of arc) nearest the goal along
        the path; else the path's end when it lies inside the horizon; else None.
        """
        path, r = self._path, self.params.d_ahead
        if np.linalg.norm(self.goal - p) <= r:
            return self.goal.copy(), path.length, True
        pts, arcs = path.circle_hits(p, r)
        ok = (arcs >= s0) & (arcs <= s0 + self.params.max_arc_ratio * r)
        if np.any(ok):
            i = int(np.flatnonzero(ok)[np.argmax(arcs[ok])])
            return pts[i], float(arcs[i]), False
        if np.linalg.norm(path.pts[-1] - p) <= r:
            return path.pts[-1].copy(), path.length, False
        return None


# Compiled per-step queries of _Path: a loop over the segments instead of numpy's (N, 2)
# temporaries (the path has hundreds of vertices; each query ran two dozen numpy calls). The
# float operations are the ones of the vectorised form they replaced, in the same order, so
# the results are the same to the bit (test_nav_waypoint.py checks against that form).
@njit(cache=True)
def closest_on_path(pts, m, arc, px, py):
    """The point of the polyline through ``pts[:m]`` (arc length ``arc[k]`` at vertex k) closest to
    (px, py): (distance, x, y, its arc length); ties go to the earliest segment. Also the
    batched training form's (arena_planners.drl.subgoals), so both compute it alike."""
    best, bx, by, s0 = np.inf, 0.0, 0.0, 0.0
    for k in range(m - 1):
        ax, ay = pts[k, 0], pts[k, 1]
        dx, dy = pts[k + 1, 0] - ax, pts[k + 1, 1] - ay
        dd = dx * dx + dy * dy
        t = 0.0
        if dd > 0:
            t = min(max(((px - ax) * dx + (py - ay) * dy) / dd, 0.0), 1.0)
        qx, qy = ax + t * dx, ay + t * dy
        ex, ey = qx - px, qy - py
        dist = math.sqrt(ex * ex + ey * ey)
        if dist < best:
            best, bx, by, s0 = dist, qx, qy, arc[k] + t * math.sqrt(dd)
    return best, bx, by, s0


@njit(cache=True)
def _circle_hits(a, d, s, seg_len, px, py, r):
    n = a.shape[0]
    pts, arcs = np.empty((2 * n, 2)), np.empty(2 * n)
    m = 0
    for k in range(n):
        fx, fy = a[k, 0] - px, a[k, 1] - py
        qa = d[k, 0] * d[k, 0] + d[k, 1] * d[k, 1]
        qb = 2.0 * (fx * d[k, 0] + fy * d[k, 1])
        qc = (fx * fx + fy * fy) - r * r
        disc = qb * qb - 4.0 * qa * qc
        if not (qa > 0 and disc >= 0):
            continue
        root = math.sqrt(disc)
        for t in ((-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)):
            if 0.0 <= t <= 1.0:
                pts[m, 0], pts[m, 1] = a[k, 0] + t * d[k, 0], a[k, 1] + t * d[k, 1]
                arcs[m] = s[k] + t * seg_len[k]
                m += 1
    return pts[:m], arcs[:m]
