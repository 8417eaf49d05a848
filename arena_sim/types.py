"""Core types shared by every part: robot limits and the observation a planner sees.

Units are SI (m, s, rad); poses are in the ``map`` frame; time is integer nanoseconds.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arena_sim.params import PARAMS_DIR, load_params, param

ROBOT_PARAMS_FILE = PARAMS_DIR / "robot.yaml"


@dataclass(frozen=True)
class RobotParams:
    """Robot limits, shared by the simulator and every planner (params/robot.yaml)."""

    radius: float = param(0.113, 0.05, 2.0, help="robot disc radius [m] (TurtleBot3 Burger)")
    v_min: float = param(0.0, -1.0, 0.0, help="minimum linear velocity [m/s]")
    v_max: float = param(0.3, 0.01, 5.0, help="maximum linear velocity [m/s]")
    w_max: float = param(2.7, 0.01, 10.0, help="maximum |angular velocity| [rad/s]")
    acc_v: float = param(2.5, 0.01, 50.0, help="linear acceleration limit [m/s^2]")
    acc_w: float = param(3.2, 0.01, 50.0, help="angular acceleration limit [rad/s^2]")
    control_dt: float = param(0.1, 0.01, 1.0, help="control step [s]")
    lidar_beams: int = param(360, 8, 4096, help="number of lidar beams over 360 degrees")
    lidar_range_max: float = param(3.5, 0.5, 30.0, help="lidar maximum range [m]")
    lidar_range_min: float = param(0.0, 0.0, 1.0, help="lidar minimum range [m]")

    @classmethod
    def load(cls, path: str | Path = ROBOT_PARAMS_FILE, overrides: dict | None = None) -> "RobotParams":
        return load_params(cls, path, "robot", overrides)

    @property
    def dt_ns(self) -> int:
        return int(round(self.control_dt * 1e9))


@dataclass(frozen=True)
class Observation:
    """What a local planner sees at one control step (stamp t_k).

    ``scan`` is float32, REP-117 (``+inf`` where a beam has no return), beam i at angle
    ``angle_min + i * angle_increment`` in the robot frame. ``subgoal`` and ``local_plan``
    (global path from the robot to the subgoal, N x 2) are filled by the intermediate
    planner; ``obstacles`` (k x 5: x, y, vx, vy, radius) only for planners that declare they
    need ground truth (CADRL).
    """

    stamp: int
    pose: np.ndarray  # (3,) x, y, theta
    velocity: np.ndarray  # (2,) v, w
    scan: np.ndarray  # (beams,) float32
    angle_min: float
    angle_increment: float
    range_max: float
    goal: np.ndarray  # (2,)
    subgoal: np.ndarray | None = None  # (2,)
    local_plan: np.ndarray | None = None  # (N, 2)
    obstacles: np.ndarray | None = None  # (k, 5)
    range_min: float = 0.0

    def replace(self, **changes) -> "Observation":
        return dataclasses.replace(self, **changes)

    def scan_points(self) -> np.ndarray:
        """Finite scan hits as (M, 2) points in the map frame."""
        r = self.scan.astype(np.float64)
        ang = self.angle_min + self.angle_increment * np.arange(r.size) + self.pose[2]
        ok = np.isfinite(r)
        return np.stack([self.pose[0] + r[ok] * np.cos(ang[ok]), self.pose[1] + r[ok] * np.sin(ang[ok])], axis=1)
