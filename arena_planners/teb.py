"""Timed Elastic Band (Rösmann et al. 2012, 2017) on the lidar scan.

The band is a sequence of poses s_0 .. s_n (x, y, theta; map frame) with time intervals
dT_0 .. dT_{n-1} between them. s_0 is the robot's pose and the position of s_n the subgoal;
everything else is optimised for the shortest time, with the constraints as weighted
penalties, as in teb_local_planner:

- time:            sqrt(w_time) * dT_i                                  (time optimal)
- velocity:        e(v_i > v_max - eps), e(v_i < v_min), e(|w_i| > w_max - eps)
- acceleration:    e(|a_i| > acc_v), e(|alpha_i| > acc_w), also from the current velocity
- non-holonomic:   (cos th_i + cos th_i+1) dy_i - (sin th_i + sin th_i+1) dx_i = 0   (arc)
- forward drive:   e(dx_i cos th_i + dy_i sin th_i < 0)
- obstacles:       e(dist(s_i, o) < radius + min_obstacle_dist) for the few scan hits
                   associated with each pose (its nearest ones),

with e(.) the hinge max(0, violation). The stacked residuals are minimised by
Levenberg-Marquardt steps (g2o's algorithm in teb_local_planner) written as one CasADi graph
per band size: residuals, their sparse Jacobian and the damped normal equations evaluate in
C++ without a Python round trip per iteration; built once per band size and cached. Each call runs a few outer iterations of: resize the band
(insert a pose where dT > dt_ref + hysteresis, remove one where dT < dt_ref - hysteresis),
associate the nearest scan hits with each pose, optimise. The band is initialised along the
local plan and warm-started from the last call's band (poses the robot passed are pruned,
the goal moved along); the first control of the band is the command. A failure (solver
error, non-finite band) is answered with a braking command, counted in ``self.failures``,
and the band is initialised afresh next time. So is a band whose first poses run through a
scan hit (``self.infeasible`` counts those), as teb_local_planner's feasibility check does.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from arena_planners.base import LocalPlanner, register
from arena_planners.geometry import resample_polyline
from arena_sim.params import param
from arena_sim.robot import clip_command, limits_array
from arena_sim.types import Observation

FAR = 1e3  # [m] where unused obstacle slots sit (their penalty is zero there)
DT_MIN = 1e-2  # [s] shortest time interval of the band
ESCAPE_SLACK = 0.02  # [m] how much closer the band may lead to a hit already inside the margin
LM_LAMBDA0 = 1e-2  # initial Levenberg-Marquardt damping


@dataclass(frozen=True)
class TEBParams:
    dt_ref: float = param(0.3, 0.02, 2.0, help="target time between band poses [s]")
    dt_hysteresis: float = param(0.1, 0.0, 1.0, help="resize the band when dT leaves dt_ref +- this [s]")
    min_samples: int = param(3, 2, 200, help="fewest poses in the band")
    max_samples: int = param(40, 3, 500, help="most poses in the band")
    outer_iterations: int = param(3, 1, 20, help="resize + associate + optimise rounds per call")
    inner_iterations: int = param(6, 1, 200, help="Levenberg-Marquardt iterations per round")
    min_obstacle_dist: float = param(0.1, 0.0, 2.0, help="wanted gap between the robot disc and a scan hit [m]")
    obstacle_range: float = param(2.0, 0.1, 30.0, help="scan hits farther from the robot are ignored [m]")
    obstacles_per_pose: int = param(3, 0, 20, help="nearest scan hits associated with each pose")
    penalty_epsilon: float = param(0.02, 0.0, 1.0, help="safety margin inside the velocity limits (teb's penalty_epsilon)")
    weight_time: float = param(1.0, 0.0, 1e4, help="time optimality")
    weight_velocity: float = param(2.0, 0.0, 1e4, help="velocity limits")
    weight_acceleration: float = param(10.0, 0.0, 1e4, help="acceleration limits")
    weight_kinematics_nh: float = param(1000.0, 0.0, 1e6, help="non-holonomic kinematics (poses on arcs)")
    weight_kinematics_forward: float = param(1000.0, 0.0, 1e6, help="forward driving (no reversing)")
    weight_obstacle: float = param(50.0, 0.0, 1e6, help="clearance from scan hits")
    feasibility_poses: int = param(5, 1, 500, help="poses from the start whose path is checked against the scan")
    reinit_distance: float = param(1.0, 0.0, 30.0, help="re-initialise the band when the subgoal jumps farther [m]")

    def __post_init__(self):
        if self.min_samples > self.max_samples:
            raise ValueError(f"key 'min_samples' = {self.min_samples} must be <= max_samples = {self.max_samples}")


@dataclass
class Band:
    """Poses (n+1, 3) and time intervals (n,) in the map frame [m, rad, s]."""

    poses: np.ndarray
    dts: np.ndarray

    @property
    def n(self) -> int:
        return len(self.dts)


def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


@register("teb")
class TEBPlanner(LocalPlanner):
    """Timed Elastic Band; see the module docstring."""

    margin_param = "min_obstacle_dist"  # keep_out = robot radius + this
    Params = TEBParams

    def __init__(self, robot, params=None):
        super().__init__(robot, params)
        self._lim = limits_array(robot)
        self._functions: dict[int, ca.Function] = {}
        self.residuals: dict[int, ca.Function] = {}
        self.reset()

    def reset(self) -> None:
        self.band: Band | None = None
        self.infeasible = 0  # commands that braked because the band ran through a scan hit

    # --- the optimisation problem, per band size ---------------------------------------------
    def _problem(self, n: int) -> ca.Function:
        """``inner_iterations`` Levenberg-Marquardt steps on the residuals of a band with n
        intervals, as one CasADi function (z, p) -> (z, cost) (built once per n, cached).

        z = (x_1..x_{n-1}, y_1..y_{n-1}, th_1..th_n, dT_0..dT_{n-1});
        p = (start pose (3), goal xy (2), current v, w (2), associated hits (n-1) x k x 2).
        """
        if n in self._functions:
            return self._functions[n]
        p, r = self.params, self.robot
        k = p.obstacles_per_pose
        z = ca.SX.sym("z", 4 * n - 2)
        par = ca.SX.sym("p", 7 + (n - 1) * k * 2)
        xs = ca.vertcat(par[0], z[0:n - 1], par[3])
        ys = ca.vertcat(par[1], z[n - 1:2 * n - 2], par[4])
        th = ca.vertcat(par[2], z[2 * n - 2:3 * n - 2])
        dts = z[3 * n - 2:4 * n - 2]
        v_now, w_now = par[5], par[6]
        hits = ca.reshape(par[7:], 2 * k, n - 1) if k and n > 1 else None

        def hinge(x):
            return ca.fmax(x, 0)

        dx, dy = xs[1:] - xs[:-1], ys[1:] - ys[:-1]
        c, s = ca.cos(th), ca.sin(th)
        cm, sm = c[:-1] + c[1:], s[:-1] + s[1:]
        norm_m = ca.sqrt(cm * cm + sm * sm + 1e-9)
        v = (dx * cm + dy * sm) / norm_m / dts  # velocity along the mean heading of each arc
        dth = ca.atan2(ca.sin(th[1:] - th[:-1]), ca.cos(th[1:] - th[:-1]))
        w = dth / dts
        eps = p.penalty_epsilon
        res = [np.sqrt(p.weight_time) * dts,
               np.sqrt(p.weight_velocity) * hinge(v - (r.v_max - eps)),
               np.sqrt(p.weight_velocity) * hinge(r.v_min - v),
               np.sqrt(p.weight_velocity) * hinge(ca.fabs(w) - (r.w_max - eps))]
        # Accelerations between consecutive intervals, and from the robot's current velocity.
        v_all = ca.vertcat(v_now, v)
        w_all = ca.vertcat(w_now, w)
        dt_pair = ca.vertcat(dts[0], 0.5 * (dts[:-1] + dts[1:]))
        acc = (v_all[1:] - v_all[:-1]) / dt_pair
        alpha = (w_all[1:] - w_all[:-1]) / dt_pair
        res += [np.sqrt(p.weight_acceleration) * hinge(ca.fabs(acc) - r.acc_v),
                np.sqrt(p.weight_acceleration) * hinge(ca.fabs(alpha) - r.acc_w),
                np.sqrt(p.weight_kinematics_nh) * (cm * dy - sm * dx),
                np.sqrt(p.weight_kinematics_forward) * hinge(-(dx * c[:-1] + dy * s[:-1]))]
        if hits is not None:
            keep_out = self.keep_out
            for j in range(k):
                ox, oy = hits[j, :].T, hits[k + j, :].T  # column i: pose i's x_0..x_k-1, y_0..y_k-1
                d = ca.sqrt((xs[1:-1] - ox) ** 2 + (ys[1:-1] - oy) ** 2 + 1e-9)
                res.append(np.sqrt(p.weight_obstacle) * hinge(keep_out - d))
        res = ca.vertcat(*res)
        fr = ca.Function("teb_r", [z, par], [res])
        fj = ca.Function("teb_j", [z, par], [ca.jacobian(res, z)])
        # The whole inner loop in one graph: no Python round trip per iteration. Each step
        # solves (J'J + lam (diag(J'J) + I)) dz = -J'r; a step that lowers the cost is taken
        # and lam shrinks, else lam grows (Marquardt's rule). Intervals stay above DT_MIN.
        zm, pm = ca.MX.sym("z", z.shape[0]), ca.MX.sym("p", par.shape[0])
        dt_mask = np.zeros(z.shape[0])
        dt_mask[3 * n - 2:] = 1.0
        rk = fr(zm, pm)
        cost, lam, zk = ca.sumsqr(rk), ca.MX(LM_LAMBDA0), zm
        for _ in range(p.inner_iterations):
            jk = fj(zk, pm)
            h = ca.mtimes(jk.T, jk)
            g = ca.mtimes(jk.T, rk)
            a = h + lam * (ca.diag(ca.diag(h)) + ca.MX.eye(z.shape[0]))
            z_try = zk - ca.solve(a, g)
            z_try = z_try + dt_mask * ca.fmax(DT_MIN - z_try, 0)
            r_try = fr(z_try, pm)
            c_try = ca.sumsqr(r_try)
            better = c_try < cost
            zk = ca.if_else(better, z_try, zk)
            rk = ca.if_else(better, r_try, rk)
            cost = ca.if_else(better, c_try, cost)
            lam = ca.if_else(better, lam / 3, lam * 10)
        lm = ca.Function("teb_lm", [zm, pm], [zk, cost])
        self._functions[n] = lm
        self.residuals[n] = fr  # kept for inspection and tests
        return lm

    # --- band bookkeeping -----------------------------------------------------------------------
    def _init_band(self, obs: Observation) -> Band:
        """Poses along the local plan every v_max * dt_ref metres, headings along the plan."""
        p, r = self.params, self.robot
        plan = obs.local_plan if obs.local_plan is not None and len(obs.local_plan) else obs.subgoal[None]
        pts = np.vstack([obs.pose[None, :2], plan, obs.subgoal[None]])
        keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6])
        pts = resample_polyline(pts[keep], r.v_max * p.dt_ref)
        if len(pts) < 2:
            pts = np.vstack([obs.pose[:2], obs.pose[:2] + 1e-3 * np.array([np.cos(obs.pose[2]), np.sin(obs.pose[2])])])
        while len(pts) - 1 < p.min_samples - 1 or len(pts) < 3:  # densify short plans
            pts = resample_polyline(pts, 0.5 * np.linalg.norm(np.diff(pts, axis=0), axis=1).max())
        pts = pts[: p.max_samples]
        d = np.diff(pts, axis=0)
        heading = np.arctan2(d[:, 1], d[:, 0])
        th = np.concatenate([[obs.pose[2]], heading])
        th[1:-1] = heading[1:]  # pose i faces the segment leaving it
        th = np.unwrap(th)
        dts = np.maximum(np.linalg.norm(d, axis=1) / r.v_max, np.abs(np.diff(th)) / r.w_max)
        return Band(np.column_stack([pts, th]), np.maximum(dts, 1e-2))

    def _update_band(self, obs: Observation) -> Band:
        """Warm start: prune the poses the robot passed, set the start and the goal."""
        band = self.band
        goal = np.asarray(obs.subgoal, float)
        if band is None or np.linalg.norm(band.poses[-1, :2] - goal) > self.params.reinit_distance:
            return self._init_band(obs)
        poses, dts = band.poses.copy(), band.dts.copy()
        look = min(len(poses) - 1, 10)  # teb prunes up to the nearest of the first poses
        i = int(np.argmin(np.linalg.norm(poses[: look, :2] - obs.pose[:2], axis=1)))
        if i > 0:
            poses, dts = poses[i:], dts[i:]
        poses[0] = obs.pose
        poses[:, 2] = np.unwrap(np.concatenate([[obs.pose[2]], poses[1:, 2]]))
        poses[-1, :2] = goal
        if len(dts) < 2:
            return self._init_band(obs)
        return Band(poses, dts)

    def _resize(self, band: Band) -> Band:
        """One pass of: insert a midpoint where dT is too long, drop a pose where it is too
        short. It runs once per outer iteration, so the band converges over the rounds
        (repeating it to convergence first made the band start with waiting intervals)."""
        return self._resize_once(band)[0]

    def _resize_once(self, band: Band) -> tuple[Band, bool]:
        p = self.params
        poses, dts = list(band.poses), list(band.dts)
        i, modified = 0, False
        while i < len(dts):
            if dts[i] > p.dt_ref + p.dt_hysteresis and len(dts) < p.max_samples:
                mid = 0.5 * (poses[i] + poses[i + 1])
                poses.insert(i + 1, mid)
                dts[i: i + 1] = [0.5 * dts[i], 0.5 * dts[i]]
                i, modified = i + 2, True
            elif (dts[i] < p.dt_ref - p.dt_hysteresis and len(dts) > max(p.min_samples - 1, 2)
                  and i + 1 < len(dts)):
                # Remove pose i+1: intervals i and i+1 merge.
                del poses[i + 1]
                dts[i: i + 2] = [dts[i] + dts[i + 1]]
                i, modified = i + 1, True
            else:
                i += 1
        return Band(np.array(poses), np.array(dts)), modified

    def _associate(self, band: Band, hits: np.ndarray) -> np.ndarray:
        """The ``obstacles_per_pose`` nearest hits of every inner pose, (n-1, k, 2); FAR-padded."""
        k = self.params.obstacles_per_pose
        inner = band.poses[1:-1, :2]
        out = np.full((len(inner), k, 2), FAR)
        if k == 0 or len(hits) == 0 or len(inner) == 0:
            return out
        d = np.linalg.norm(inner[:, None, :] - hits[None, :, :], axis=2)
        m = min(k, len(hits))
        idx = np.argpartition(d, m - 1, axis=1)[:, :m]
        out[:, :m] = hits[idx]
        return out

    # --- the planner --------------------------------------------------------------------------------
    def compute(self, obs: Observation) -> tuple[float, float]:
        p = self.params
        v0, w0 = float(obs.velocity[0]), float(obs.velocity[1])
        hits = obs.scan_points()
        hits = hits[np.linalg.norm(hits - obs.pose[:2], axis=1) <= p.obstacle_range]
        try:
            band = self._update_band(obs)
            for _ in range(p.outer_iterations):
                band = self._resize(band)
                band = self._optimise(band, obs, hits)
            ok = np.all(np.isfinite(band.poses)) and np.all(np.isfinite(band.dts)) and np.all(band.dts > 0)
        except (RuntimeError, ValueError, np.linalg.LinAlgError):
            ok = False
        if not ok:
            self.failures += 1
            self.band = None
            return self._clip(0.0, 0.0, v0, w0)
        if not self._feasible(band, hits):
            # As teb_local_planner: a band whose first stretch runs through a scan hit (it can
            # stretch across a wall between two poses) is not driven; brake and start afresh.
            self.infeasible += 1
            self.band = None
            return self._clip(0.0, 0.0, v0, w0)
        self.band = band
        return self._command(band, v0, w0)

    def _feasible(self, band: Band, hits: np.ndarray) -> bool:
        """The path through the first ``feasibility_poses`` poses, sampled every 2 cm, keeps the
        robot disc off every scan hit."""
        if len(hits) == 0:
            return True
        m = min(self.params.feasibility_poses, band.n) + 1
        pts = [band.poses[0, :2][None]]
        for a, b in zip(band.poses[: m - 1, :2], band.poses[1:m, :2]):
            k = max(int(np.ceil(np.linalg.norm(b - a) / 0.02)), 1)
            pts.append(a + (b - a) * (np.arange(1, k + 1) / k)[:, None])
        pts = np.vstack(pts)
        d = np.sqrt(((pts[:, None, :] - hits[None, :, :]) ** 2).sum(2))
        # Inside the margin at the start (an infeasible start, or an obstacle that came close),
        # the path may lead at most ESCAPE_SLACK closer to those hits, never nearer contact than
        # half of that: braking there would leave the robot a sitting duck.
        r = self.robot.radius
        inside = d[0] < self.keep_out
        if not inside.any():
            return bool(d.min() >= r)
        d_now = d[0, inside].min()
        floor = min(max(d_now - ESCAPE_SLACK, r + 0.5 * ESCAPE_SLACK), d_now - 1e-3)
        return bool(d[:, inside].min() >= floor and (inside.all() or d[:, ~inside].min() >= r))

    def _optimise(self, band: Band, obs: Observation, hits: np.ndarray) -> Band:
        n = band.n
        lm = self._problem(n)
        par = np.concatenate([band.poses[0], band.poses[-1, :2], obs.velocity[:2],
                              self._associate(band, hits).transpose(0, 2, 1).reshape(-1)])
        z0 = np.concatenate([band.poses[1:-1, 0], band.poses[1:-1, 1], band.poses[1:, 2], band.dts])
        z, _ = lm(z0, par)
        z = z.full().ravel()
        poses = band.poses.copy()
        poses[1:-1, 0], poses[1:-1, 1] = z[0:n - 1], z[n - 1:2 * n - 2]
        poses[1:, 2] = z[2 * n - 2:3 * n - 2]
        return Band(poses, z[3 * n - 2:])

    def _command(self, band: Band, v0: float, w0: float) -> tuple[float, float]:
        """The first control of the band: the velocity from pose 0 to pose 1 over dT_0."""
        d = band.poses[1, :2] - band.poses[0, :2]
        th0, th1 = band.poses[0, 2], band.poses[1, 2]
        mean = np.array([np.cos(th0) + np.cos(th1), np.sin(th0) + np.sin(th1)])
        mean /= max(np.linalg.norm(mean), 1e-9)
        dt = band.dts[0]
        v = float(d @ mean) / dt
        w = float(_wrap(th1 - th0)) / dt
        return self._clip(v, w, v0, w0)

    def _clip(self, v: float, w: float, v0: float, w0: float) -> tuple[float, float]:
        """Into the limits and the acceleration window of (v0, w0) (penalties only approximate them), by the
        simulator's own rule (arena_sim.robot.clip_command)."""
        return clip_command(v, w, v0, w0, self._lim)
