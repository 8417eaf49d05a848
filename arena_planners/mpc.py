"""Model predictive control of a unicycle with CasADi, obstacles from the lidar scan.

Every call solves, over a horizon of ``horizon`` steps of ``dt`` seconds,

    min  sum_k  w_track |p_k - r_k|^2 + w_goal |p_k - g|^2 + w_heading (1 - cos(theta_k - psi_k)) + w_w w_k^2
              + w_dv (v_k - v_{k-1})^2 + w_dw (w_k - w_{k-1})^2 + w_slack s_k + w_slack2 s_k^2
         + w_terminal |p_N - g|^2
    s.t. x_{k+1} = f(x_k, u_k) (unicycle, midpoint heading), x_0 = the robot's pose,
         v_min <= v_k <= v_max, |w_k| <= w_max, |u_k - u_{k-1}| <= acc * dt (u_{-1}: current velocity),
         |p_{k+1} - c_j| >= r_j - s_k, s_k >= 0 for each obstacle circle j,

where r_k are points along the local plan at v_max spacing (tracking) and psi_k the plan's
direction there (without it, standing still is a stationary point whatever the heading, as
positions do not depend on the heading at v = 0), g the subgoal, and the
circles c_j, r_j cluster the scan hits (world frame) into at most ``max_obstacles`` cells,
inflated by the robot radius and ``safety_margin``. The slack keeps the problem feasible when
the robot starts inside the margin; its penalty drives the robot out.

The NLP is built once (casadi Opti -> ``to_function`` with parameters for the state, plan,
subgoal and circles). The states carry the previous control, so every constraint couples
one stage only and fatrop can exploit the stage structure (../shared/MEASUREMENTS.md: about
1 ms against 4.5 ms for IPOPT); ``solver: ipopt`` is the alternative. Each solve is
warm-started from the previous solution shifted by one step; as that start is close to the
solution, the barrier starts small (``mu_init`` 0.01 against fatrop's 0.1) and a tolerance of
1e-3 suffices: median 7 iterations instead of 11 on bench/local_planners.py. A solve from
standing still (no warm start) uses ``cold_mu_init`` (0.1): with the small barrier such a solve
could need more than ``max_iter`` iterations when the robot starts inside its margin. A failed solve is answered with
a braking command (``self.failures`` counts them) and the next solve starts from standing still.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numba import njit

from arena_planners.base import LocalPlanner, register
from arena_planners.geometry import cell_key, project_on_polyline, resample_polyline
from arena_sim.params import param
from arena_sim.robot import clip_command, limits_array
from arena_sim.types import Observation

FAR = 1e3  # [m] where unused obstacle slots sit (they are also switched off)


@dataclass(frozen=True)
class MPCParams:
    horizon: int = param(20, 2, 200, help="prediction horizon N [steps]")
    dt: float = param(0.1, 0.01, 1.0, help="prediction step [s]")
    solver: str = param("fatrop", choices=("fatrop", "ipopt"), help="NLP solver (fatrop exploits the stage structure)")
    max_iter: int = param(100, 5, 3000, help="solver iteration limit")
    tol: float = param(1e-3, 1e-10, 1e-1, help="solver convergence tolerance")
    mu_init: float = param(0.01, 1e-6, 10.0, help="initial barrier parameter (small: the warm start is near the solution)")
    cold_mu_init: float = param(0.1, 1e-6, 10.0, help="initial barrier parameter of a solve from standing still (no warm start)")
    max_obstacles: int = param(10, 0, 100, help="most obstacle circles kept from the scan (nearest first)")
    obstacle_cell: float = param(0.2, 0.02, 2.0, help="scan hits are clustered into cells of this size [m]")
    obstacle_range: float = param(2.0, 0.1, 30.0, help="scan hits farther from the robot are ignored [m]")
    safety_margin: float = param(0.1, 0.0, 2.0, help="wanted gap between the robot disc and an obstacle circle [m]")
    weight_track: float = param(5.0, 0.0, 1e4, help="tracking of the local plan (points at v_max spacing)")
    weight_heading: float = param(1.0, 0.0, 1e4, help="alignment with the local plan's direction")
    weight_goal: float = param(0.5, 0.0, 1e4, help="running distance to the subgoal")
    weight_terminal: float = param(10.0, 0.0, 1e4, help="terminal distance to the subgoal")
    weight_w: float = param(0.05, 0.0, 1e4, help="angular velocity effort")
    weight_dv: float = param(1.0, 0.0, 1e4, help="smoothness of v (change per step)")
    weight_dw: float = param(0.1, 0.0, 1e4, help="smoothness of w (change per step)")
    weight_slack: float = param(100.0, 0.0, 1e6, help="linear penalty on obstacle slack (exact penalty)")
    weight_slack2: float = param(1000.0, 0.0, 1e7, help="quadratic penalty on obstacle slack")


def cluster_obstacles(points: np.ndarray, center: np.ndarray, cell: float, max_count: int) -> np.ndarray:
    """Circles (k, 3) x, y, radius covering ``points`` (M, 2), one per ``cell``-sized square,
    the ``max_count`` nearest to ``center`` (by distance to the circle's edge), nearest first."""
    if len(points) == 0 or max_count == 0:
        return np.zeros((0, 3))
    cx, cy, radius, edge = _cells(np.asarray(points, float), float(center[0]), float(center[1]), float(cell))
    order = np.argsort(edge)[:max_count]  # numpy's sort: equal edges keep numpy's order
    return np.stack([cx[order], cy[order], radius[order]], axis=1)


@njit(cache=True)
def _cells(points: np.ndarray, cx0: float, cy0: float, cell: float):
    """Per occupied cell, in the order of its key (np.unique's): the mean of its points, the
    largest distance of a point from that mean, and the circle's edge distance from (cx0, cy0).

    Compiled, bit for bit the numpy formulation it replaced (np.unique's inverse, np.bincount's
    sums in point order, np.maximum.at; test_local_mpc compares them)."""
    m = points.shape[0]
    key = np.empty(m, np.int64)
    for i in range(m):
        key[i] = cell_key(points[i, 0], points[i, 1], cell)
    uniq = np.unique(key)
    idx = np.searchsorted(uniq, key)
    n = uniq.shape[0]
    count, sx, sy = np.zeros(n), np.zeros(n), np.zeros(n)
    for i in range(m):
        count[idx[i]] += 1.0
        sx[idx[i]] += points[i, 0]
        sy[idx[i]] += points[i, 1]
    cx, cy = sx / count, sy / count
    radius = np.zeros(n)
    for i in range(m):
        spread, r = math.hypot(points[i, 0] - cx[idx[i]], points[i, 1] - cy[idx[i]]), radius[idx[i]]
        if r == r and not spread <= r:  # np.maximum: a nan wins
            radius[idx[i]] = spread
    edge = np.empty(n)
    for k in range(n):
        edge[k] = math.hypot(cx[k] - cx0, cy[k] - cy0) - radius[k]
    return cx, cy, radius, edge


def plan_reference(plan: np.ndarray, xy: np.ndarray, spacing: float, n: int, heading: float) -> np.ndarray:
    """n reference points (n, 3): x, y, direction [rad] along ``plan`` every ``spacing`` metres
    from the robot's foot on it, held at the plan's end. The direction is the plan's, unwrapped
    next to ``heading`` (the robot's); a plan without length points from ``xy`` to its end."""
    plan = np.asarray(plan, float).reshape(-1, 2)
    if len(plan) > 1:
        plan = resample_polyline(plan, 0.05)
    if len(plan) < 2 or np.linalg.norm(plan[-1] - plan[0]) < 1e-9:
        d = plan[-1] - np.asarray(xy, float)
        psi = np.arctan2(d[1], d[0]) if np.linalg.norm(d) > 1e-9 else heading
        return np.tile(np.array([plan[-1, 0], plan[-1, 1], psi]), (n, 1))
    seg = np.linalg.norm(np.diff(plan, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    _, s0 = project_on_polyline(np.asarray(xy, float)[None], plan)
    q = np.minimum(s0[0] + spacing * np.arange(1, n + 1), s[-1])
    d = np.diff(plan, axis=0)
    seg_dir = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    psi = seg_dir[np.clip(np.searchsorted(s, q, side="right") - 1, 0, len(seg_dir) - 1)]
    psi -= 2 * np.pi * np.round((psi[0] - heading) / (2 * np.pi))
    return np.stack([np.interp(q, s, plan[:, 0]), np.interp(q, s, plan[:, 1]), psi], axis=1)


@register("mpc")
class MPCPlanner(LocalPlanner):
    """CasADi MPC; see the module docstring. ``self.failures`` counts failed solves."""

    margin_param = "safety_margin"  # keep_out = robot radius + this
    Params = MPCParams

    def __init__(self, robot, params=None):
        super().__init__(robot, params)
        self._lim = limits_array(robot)
        self._solve = self._build(self.params.mu_init)
        # From standing still (after a reset or a failure) the guess is far from the solution:
        # with the warm start's small barrier, a start 2 cm from a wall took over 100 iterations.
        self._solve_cold = self._build(self.params.cold_mu_init)
        self.reset()

    def reset(self) -> None:
        self._guess = None  # (X (5, N+1), U (3, N)) from the last solve, or None: standing still
        self.last_iterations = 0

    def _build(self, mu_init: float) -> ca.Function:
        p, robot, n, dt = self.params, self.robot, self.params.horizon, self.params.dt
        k_obs = p.max_obstacles
        opti = ca.Opti()
        x0 = opti.parameter(5)  # x, y, theta, v, w (current velocity)
        ref = opti.parameter(3, n)  # x, y, direction of the plan
        goal = opti.parameter(2)
        obst = opti.parameter(4, max(k_obs, 1))  # x, y, keep-out radius, active (0/1)
        # Stage by stage: z_k = (x, y, theta, v_{k-1}, w_{k-1}), u_k = (v_k, w_k, slack_k).
        zs, us = [], []
        for _ in range(n):
            zs.append(opti.variable(5))
            us.append(opti.variable(3))
        zs.append(opti.variable(5))
        cost = 0
        for k in range(n):
            z, u = zs[k], us[k]
            th = z[2] + 0.5 * dt * u[1]
            z_next = ca.vertcat(z[0] + dt * u[0] * ca.cos(th), z[1] + dt * u[0] * ca.sin(th),
                                z[2] + dt * u[1], u[0], u[1])
            opti.subject_to(zs[k + 1] == z_next)
            if k == 0:
                opti.subject_to(z == x0)
            # The first step is bounded by the acceleration window of the control step.
            step = robot.control_dt if k == 0 else dt
            opti.subject_to(opti.bounded(robot.v_min, u[0], robot.v_max))
            opti.subject_to(opti.bounded(-robot.w_max, u[1], robot.w_max))
            opti.subject_to(opti.bounded(-robot.acc_v * step, u[0] - z[3], robot.acc_v * step))
            opti.subject_to(opti.bounded(-robot.acc_w * step, u[1] - z[4], robot.acc_w * step))
            opti.subject_to(u[2] >= 0)
            if k_obs:
                dx = z_next[0] - obst[0, :]
                dy = z_next[1] - obst[1, :]
                # Distance (not squared) keeps the constraint well scaled; +1e-6 keeps sqrt smooth.
                gap = obst[3, :] * (obst[2, :] - ca.sqrt(dx * dx + dy * dy + 1e-6))
                opti.subject_to(gap.T - u[2] <= 0)
            cost += (p.weight_track * ca.sumsqr(z_next[0:2] - ref[0:2, k])
                     + p.weight_heading * (1 - ca.cos(z_next[2] - ref[2, k]))
                     + p.weight_goal * ca.sumsqr(z_next[0:2] - goal)
                     + p.weight_w * u[1] ** 2
                     + p.weight_dv * (u[0] - z[3]) ** 2 + p.weight_dw * (u[1] - z[4]) ** 2
                     + p.weight_slack * u[2] + p.weight_slack2 * u[2] ** 2)
        cost += p.weight_terminal * ca.sumsqr(zs[n][0:2] - goal)
        opti.minimize(cost)
        if p.solver == "fatrop":
            opti.solver("fatrop", {"structure_detection": "auto", "expand": True, "print_time": False,
                                   "debug": False, "fatrop.print_level": 0, "fatrop.tol": p.tol,
                                   "fatrop.max_iter": p.max_iter,
                                   "fatrop.mu_init": mu_init})
        else:
            opti.solver("ipopt", {"expand": True, "print_time": False, "ipopt.print_level": 0,
                                  "ipopt.sb": "yes", "ipopt.tol": p.tol, "ipopt.max_iter": p.max_iter,
                                  "ipopt.mu_init": mu_init})
        z_all, u_all = ca.horzcat(*zs), ca.horzcat(*us)
        return opti.to_function("mpc", [x0, ref, goal, obst, z_all, u_all], [z_all, u_all])

    def obstacle_circles(self, obs: Observation) -> np.ndarray:
        """Scan hits clustered into keep-out circles (k, 3): x, y (map frame), radius [m]
        (cluster radius + robot radius + safety margin)."""
        p = self.params
        pts = obs.scan_points()
        pts = pts[np.hypot(pts[:, 0] - obs.pose[0], pts[:, 1] - obs.pose[1]) <= p.obstacle_range]
        c = cluster_obstacles(pts, obs.pose[:2], p.obstacle_cell, p.max_obstacles)
        c[:, 2] += self.keep_out
        return c

    def compute(self, obs: Observation) -> tuple[float, float]:
        p, robot, n = self.params, self.robot, self.params.horizon
        v0, w0 = float(obs.velocity[0]), float(obs.velocity[1])
        x0 = np.array([obs.pose[0], obs.pose[1], obs.pose[2], v0, w0], float)
        plan = obs.local_plan if obs.local_plan is not None and len(obs.local_plan) else obs.subgoal[None]
        ref = plan_reference(np.vstack([plan, obs.subgoal[None]]), obs.pose[:2], robot.v_max * p.dt, n,
                             float(obs.pose[2]))
        circles = self.obstacle_circles(obs)
        obst = np.zeros((4, max(p.max_obstacles, 1)))
        obst[0:2] = FAR
        obst[0:3, : len(circles)] = circles.T
        obst[3, : len(circles)] = 1.0

        solve = self._solve if self._guess is not None else self._solve_cold
        z_guess, u_guess = self._initial_guess(x0)
        try:
            z_sol, u_sol = solve(x0, ref.T, obs.subgoal, obst, z_guess, u_guess)
            stats = solve.stats()
            ok = bool(stats.get("success", False))
            self.last_iterations = int(stats.get("iter_count", -1))
            z_sol, u_sol = np.array(z_sol), np.array(u_sol)
            ok = ok and np.all(np.isfinite(z_sol)) and np.all(np.isfinite(u_sol))
        except RuntimeError:  # casadi raises on evaluation errors (NaN in a function)
            ok = False
        if not ok:
            self.failures += 1
            self._guess = None
            return self._brake(v0, w0)
        self._guess = (z_sol, u_sol)
        return self._clip(float(u_sol[0, 0]), float(u_sol[1, 0]), v0, w0)

    def _initial_guess(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The last solution shifted by one step, else standing still at x0 (which keeps IPOPT
        and fatrop away from infeasible straight-line guesses through obstacles)."""
        n = self.params.horizon
        if self._guess is None:
            z = np.tile(x0[:, None], (1, n + 1))
            z[3:5] = 0.0
            return z, np.zeros((3, n))
        z_prev, u_prev = self._guess
        z = np.concatenate([z_prev[:, 1:], z_prev[:, -1:]], axis=1)
        u = np.concatenate([u_prev[:, 1:], u_prev[:, -1:]], axis=1)
        # The solution's heading is unwrapped; bring it next to the measured one.
        z[2] -= 2 * np.pi * np.round((z[2, 0] - x0[2]) / (2 * np.pi))
        z[:, 0] = x0
        return z, u

    def _clip(self, v: float, w: float, v0: float, w0: float) -> tuple[float, float]:
        """Into the limits and the acceleration window of (v0, w0) (the solver meets them up to its tolerance), by the
        simulator's own rule (arena_sim.robot.clip_command)."""
        return clip_command(v, w, v0, w0, self._lim)

    def _brake(self, v0: float, w0: float) -> tuple[float, float]:
        """Safe command: slow down and stop turning as fast as the window allows."""
        return self._clip(0.0, 0.0, v0, w0)
