"""CADRL's observation, shared by the training environment and the deployed planner.

``[self (5) | agent count (1) | K agents x 7]``, physical units, robot frame (x forward, y left):
- self: subgoal distance [m], subgoal angle [rad, in [-pi, pi)], the robot's v [m/s] and w
  [rad/s], its radius [m];
- each agent (a dynamic obstacle within ``sense_range`` of the robot's centre): position x, y,
  velocity vx, vy (all in the robot frame), radius, centre distance, and radius sum (its radius
  plus the robot's), as GA3C-CADRL gives them;
- the agents are sorted by decreasing distance and packed at the end, the closest last (the
  recurrent reader meets it last, so it weighs most), the slots before them are zeros; with more
  than K agents in range the K closest are kept. Agents with a non-finite field are left out:
  their state is unknown, and a NaN would poison every output.
Walls and boxes are not in it: CADRL knows static obstacles only through the subgoals of the
global path, as in the paper's baseline. Every function works on a batch (leading dimensions).
"""
from __future__ import annotations

import numpy as np

from arena_planners.drl.observation import subgoal_polar

SELF_SIZE = 5
AGENT_SIZE = 7


def obs_size(max_agents: int) -> int:
    return SELF_SIZE + 1 + AGENT_SIZE * int(max_agents)


def agent_observation(pose: np.ndarray, velocity: np.ndarray, subgoal: np.ndarray, obstacles: np.ndarray,
                      n_obstacles: np.ndarray | int | None, robot_radius: float, max_agents: int,
                      sense_range: float) -> np.ndarray:
    """pose (..., 3), velocity (..., 2) as (v, w), subgoal (..., 2), obstacles (..., M, 5) rows x, y,
    vx, vy, radius in the map frame of which the first ``n_obstacles`` are real -> (..., obs_size) float32."""
    pose = np.asarray(pose, dtype=np.float64)
    lead = pose.shape[:-1]
    obstacles = np.asarray(obstacles, dtype=np.float64).reshape(lead + (-1, 5))
    m = obstacles.shape[-2]
    K = int(max_agents)
    dist, ang = subgoal_polar(pose, subgoal)
    vel = np.asarray(velocity, dtype=np.float64).reshape(lead + (2,))
    own = np.concatenate([dist[..., None], ang[..., None], vel, np.full(lead + (1,), float(robot_radius))], axis=-1)

    count = np.full(lead, m) if n_obstacles is None else np.broadcast_to(np.asarray(n_obstacles), lead)
    c, s = np.cos(pose[..., 2])[..., None], np.sin(pose[..., 2])[..., None]
    dx, dy = obstacles[..., 0] - pose[..., 0:1], obstacles[..., 1] - pose[..., 1:2]
    px, py = c * dx + s * dy, -s * dx + c * dy
    vx, vy = c * obstacles[..., 2] + s * obstacles[..., 3], -s * obstacles[..., 2] + c * obstacles[..., 3]
    radius = obstacles[..., 4]
    centre = np.hypot(px, py)
    agents = np.stack([px, py, vx, vy, radius, centre, radius + float(robot_radius)], axis=-1)  # (..., M, 7)
    valid = (np.arange(m) < count[..., None]) & np.isfinite(agents).all(axis=-1) & (centre <= sense_range)
    # Sort: the padding first, then the agents from the farthest to the closest; keep the last K.
    key = np.where(valid, -centre, -np.inf)
    order = np.argsort(key, axis=-1, kind="stable")[..., -K:] if m else np.zeros(lead + (0,), dtype=np.int64)
    picked = np.take_along_axis(agents, order[..., None], axis=-2)
    keep = np.take_along_axis(valid, order, axis=-1)
    picked = np.where(keep[..., None], picked, 0.0)
    out = np.zeros(lead + (K, AGENT_SIZE))
    if picked.shape[-2]:
        out[..., K - picked.shape[-2]:, :] = picked
    n_seen = keep.sum(axis=-1).astype(np.float64)[..., None]
    return np.concatenate([own, n_seen, out.reshape(lead + (K * AGENT_SIZE,))], axis=-1).astype(np.float32)


def nearest_clearance(obs: np.ndarray, max_agents: int) -> np.ndarray:
    """Gap [m] between the robot's disc and the closest agent's in ``obs`` (inf without agents):
    the danger term of the training reward reads it where ARENA's reads the scan."""
    obs = np.asarray(obs)
    agents = obs[..., SELF_SIZE + 1:].reshape(obs.shape[:-1] + (int(max_agents), AGENT_SIZE))
    n = obs[..., SELF_SIZE].astype(int)
    gap = agents[..., 5] - agents[..., 6]
    real = np.arange(int(max_agents)) >= int(max_agents) - n[..., None]
    return np.where(real, gap, np.inf).min(axis=-1)
