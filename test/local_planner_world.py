"""A tiny analytic world for local-planner tests: walls (segments) and moving circles.

The scan is computed exactly (ray-segment and ray-circle intersections), so the tests do not
depend on the simulator. ``closed_loop`` drives a planner with an exact unicycle integrator
and reports the trajectory, every command and the clearance at every step.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from arena_sim.types import Observation, RobotParams


@dataclass
class TinyWorld:
    """Walls as segments ((k, 4): x0, y0, x1, y1) and circles ((m, 5): x, y, vx, vy, r), map frame [m]."""

    walls: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    circles: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))

    def circles_at(self, t: float) -> np.ndarray:
        c = np.array(self.circles, dtype=float, copy=True).reshape(-1, 5)
        c[:, 0:2] += t * c[:, 2:4]
        return c

    def scan(self, pose, t: float, beams: int = 360, range_max: float = 3.5) -> np.ndarray:
        """Ranges (float32, +inf where nothing is hit within range_max) for beams from -pi."""
        ang = pose[2] - np.pi + 2 * np.pi / beams * np.arange(beams)
        d = np.stack([np.cos(ang), np.sin(ang)], axis=1)  # (B, 2)
        o = np.asarray(pose[:2], float)
        best = np.full(beams, np.inf)
        w = np.asarray(self.walls, float).reshape(-1, 4)
        if len(w):
            a, e = w[:, 0:2], w[:, 2:4] - w[:, 0:2]  # segment a + s e, s in [0, 1]
            # Solve o + t d = a + s e for every (beam, segment) pair (Cramer's rule).
            den = d[:, None, 0] * (-e[None, :, 1]) - d[:, None, 1] * (-e[None, :, 0])
            rx, ry = a[None, :, 0] - o[0], a[None, :, 1] - o[1]
            with np.errstate(divide="ignore", invalid="ignore"):
                t_hit = (rx * (-e[None, :, 1]) - ry * (-e[None, :, 0])) / den
                s_hit = (d[:, None, 0] * ry - d[:, None, 1] * rx) / den
            ok = (np.abs(den) > 1e-12) & (t_hit >= 0) & (s_hit >= 0) & (s_hit <= 1)
            best = np.minimum(best, np.where(ok, t_hit, np.inf).min(axis=1))
        c = self.circles_at(t)
        if len(c):
            oc = o[None, :] - c[:, 0:2]  # (m, 2)
            b = d @ oc.T  # (B, m)
            q = (oc ** 2).sum(1)[None, :] - c[None, :, 4] ** 2
            disc = b ** 2 - q
            with np.errstate(invalid="ignore"):
                t_hit = -b - np.sqrt(disc)
            ok = (disc >= 0) & (t_hit >= 0)
            best = np.minimum(best, np.where(ok, t_hit, np.inf).min(axis=1))
        best[best > range_max] = np.inf
        return best.astype(np.float32)

    def clearance(self, xy, t: float) -> float:
        """Distance from point xy to the nearest wall or circle surface [m] (negative inside a circle)."""
        p = np.asarray(xy, float)
        out = np.inf
        w = np.asarray(self.walls, float).reshape(-1, 4)
        if len(w):
            a, e = w[:, 0:2], w[:, 2:4] - w[:, 0:2]
            s = np.clip(((p - a) * e).sum(1) / np.maximum((e ** 2).sum(1), 1e-12), 0, 1)
            out = min(out, np.linalg.norm(a + s[:, None] * e - p, axis=1).min())
        c = self.circles_at(t)
        if len(c):
            out = min(out, (np.linalg.norm(c[:, 0:2] - p, axis=1) - c[:, 4]).min())
        return float(out)


def straight_plan(start_xy, goal_xy, spacing: float = 0.05) -> np.ndarray:
    start_xy, goal_xy = np.asarray(start_xy, float), np.asarray(goal_xy, float)
    n = max(2, int(np.ceil(np.linalg.norm(goal_xy - start_xy) / spacing)) + 1)
    return np.linspace(start_xy, goal_xy, n)


def local_plan_from(path: np.ndarray, xy) -> np.ndarray:
    """The global ``path`` from the robot's closest point on it on, as the waypoint generator
    hands it over (arena_waypoint: the path from that point to the subgoal)."""
    path = np.asarray(path, float)
    p = np.asarray(xy, float)
    a, e = path[:-1], np.diff(path, axis=0)
    s = np.clip(((p - a) * e).sum(1) / np.maximum((e * e).sum(1), 1e-12), 0.0, 1.0)
    foot = a + s[:, None] * e
    i = int(np.argmin(np.linalg.norm(foot - p, axis=1)))
    return np.vstack([foot[i], path[i + 1:]])


def make_obs(world: TinyWorld, pose, velocity, subgoal, local_plan=None, t: float = 0.0,
             robot: RobotParams | None = None) -> Observation:
    robot = robot or RobotParams()
    pose = np.asarray(pose, float)
    subgoal = np.asarray(subgoal, float)
    if local_plan is None:
        local_plan = straight_plan(pose[:2], subgoal)
    return Observation(
        stamp=int(round(t * 1e9)), pose=pose, velocity=np.asarray(velocity, float),
        scan=world.scan(pose, t, robot.lidar_beams, robot.lidar_range_max),
        angle_min=-np.pi, angle_increment=2 * np.pi / robot.lidar_beams,
        range_max=robot.lidar_range_max, goal=subgoal.copy(), subgoal=subgoal,
        local_plan=np.asarray(local_plan, float))


@dataclass
class Run:
    poses: np.ndarray  # (T+1, 3)
    commands: np.ndarray  # (T, 2)
    velocities: np.ndarray  # (T, 2) the velocity each command was computed from
    clearance: np.ndarray  # (T+1,) distance robot centre -> nearest obstacle surface [m]
    reached_step: int | None  # first step within tol of the subgoal

    def min_gap(self, radius: float) -> float:
        """Smallest distance between the robot's disc and any obstacle [m] (< 0: collision)."""
        return float(self.clearance.min() - radius)


def unicycle_step(pose, v, w, dt):
    x, y, th = pose
    if abs(w) < 1e-9:
        return np.array([x + v * dt * np.cos(th), y + v * dt * np.sin(th), th])
    th1 = th + w * dt
    return np.array([x + v / w * (np.sin(th1) - np.sin(th)), y - v / w * (np.cos(th1) - np.cos(th)),
                     np.arctan2(np.sin(th1), np.cos(th1))])


def closed_loop(planner, world: TinyWorld, start, subgoal, steps: int, robot: RobotParams | None = None,
                tol: float = 0.15, path=None, stop_at_goal: bool = True) -> Run:
    """Drive ``planner`` from ``start`` towards a fixed ``subgoal`` for at most ``steps`` control steps.

    ``path`` (default: the straight line start -> subgoal) plays the global path: each
    observation's local plan is its part from the robot on (``local_plan_from``)."""
    path = np.asarray(path, float) if path is not None else np.array([start[:2], subgoal], float)
    robot = robot or RobotParams()
    planner.reset()
    pose, vel = np.asarray(start, float), np.zeros(2)
    poses, cmds, vels, clear = [pose], [], [], [world.clearance(pose[:2], 0.0)]
    reached = None
    for k in range(steps):
        t = k * robot.control_dt
        obs = make_obs(world, pose, vel, subgoal, local_plan_from(path, pose[:2]), t, robot)
        v, w = planner.compute(obs)
        cmds.append((v, w))
        vels.append(vel.copy())
        pose = unicycle_step(pose, v, w, robot.control_dt)
        vel = np.array([v, w], float)
        poses.append(pose)
        clear.append(world.clearance(pose[:2], t + robot.control_dt))
        if reached is None and np.linalg.norm(pose[:2] - np.asarray(subgoal)) < tol:
            reached = k + 1
            if stop_at_goal:
                break
    return Run(np.array(poses), np.array(cmds, float).reshape(-1, 2), np.array(vels).reshape(-1, 2),
               np.array(clear), reached)
