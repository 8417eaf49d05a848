"""The paper's reward (Kaestner et al., Sec. "Reward System"), one term per key, batched.

R = r_s + r_c + r_d + r_p + r_m (+ r_t + r_o, not in the paper, 0 by default) with
- success  r_s = +15 when the robot is within the goal radius,
- collision r_c = -10 when it touches a wall or an obstacle (the episode ends in training),
- danger   r_d = -0.15 while the gap between the robot's disc and the closest scan hit is under
  ``safe_clearance`` (so the danger zone follows the robot's radius from params/robot.yaml),
- progress r_p = 0.25 d if d >= 0 else 0.4 d, d = |p_{t-1} - g_{t-1}| - |p_t - g_{t-1}|, measured
  against the previous step's subgoal g_{t-1} (the subgoal moves with the robot, so the distance
  to the current one barely changes),
- move     r_m = -0.01 when the robot did not move (displacement under ``still_distance``),
- time     r_t = ``time`` every step (not in the paper, so 0 by default: a cost of waiting, for an
  agent that learns to circle in a doorway until the traffic clears, which in a busy corridor it
  never does),
- timeout  r_o = ``timeout`` on the step that reaches the time limit (not in the paper, so 0 by
  default). A time limit truncates the episode and the update bootstraps from the last state, so
  without this term waiting out the clock costs nothing, while a collision costs 10: a policy
  that grows timid loses nothing by it.
Every value is a parameter (params/drl_train.yaml, section ``reward``); each term's value goes
into the step's info so it can be logged and tested.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arena_sim.params import param

TERMS = ("success", "collision", "danger", "progress", "move", "time", "timeout")


@dataclass(frozen=True)
class RewardParams:
    success: float = param(15.0, 0.0, 1000.0, help="reward on reaching the goal")
    collision: float = param(-10.0, -1000.0, 0.0, help="reward on a collision")
    danger: float = param(-0.15, -100.0, 0.0, help="reward per step while the closest scan hit is nearer than safe_clearance to the robot's disc")
    safe_clearance: float = param(0.1, 0.0, 10.0, help="gap from the robot's disc to a scan hit below which the danger term applies [m]")
    progress_gain: float = param(0.25, 0.0, 100.0, help="w_p: reward per metre of progress towards the subgoal")
    regress_gain: float = param(0.4, 0.0, 100.0, help="w_n: penalty per metre moved away from the subgoal")
    move: float = param(-0.01, -100.0, 0.0, help="reward per step in which the robot did not move")
    still_distance: float = param(1e-3, 0.0, 1.0, help="displacement per step under which the robot counts as not moving [m]")
    time: float = param(0.0, -100.0, 0.0, help="reward every step (not in the paper: 0); a cost of taking long")
    timeout: float = param(0.0, -1000.0, 0.0, help="reward on the step that reaches the time limit (not in the paper: 0)")


def reward_terms(p: RewardParams, prev_position: np.ndarray, position: np.ndarray, prev_subgoal: np.ndarray,
                 min_clearance: np.ndarray, reached: np.ndarray, collided: np.ndarray,
                 timed_out: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Each term for N transitions (all arrays have leading dimension N; positions in m, map frame).

    ``min_clearance``: closest scan reading after the step minus the robot's radius (m); ``reached``/``collided``/``timed_out``
    (the step reached the time limit; None: never): bool.
    Returns {term: (N,) float64}; the reward is their sum (``total``).
    """
    prev_position = np.asarray(prev_position, dtype=np.float64)
    position = np.asarray(position, dtype=np.float64)
    prev_subgoal = np.asarray(prev_subgoal, dtype=np.float64)
    d = (np.linalg.norm(prev_position - prev_subgoal, axis=-1) - np.linalg.norm(position - prev_subgoal, axis=-1))
    moved = np.linalg.norm(position - prev_position, axis=-1)
    return {
        "success": np.where(reached, p.success, 0.0),
        "collision": np.where(collided, p.collision, 0.0),
        "danger": np.where(np.asarray(min_clearance) < p.safe_clearance, p.danger, 0.0),
        "progress": np.where(d >= 0.0, p.progress_gain * d, p.regress_gain * d),
        "move": np.where(moved < p.still_distance, p.move, 0.0),
        "time": np.full(moved.shape, p.time),
        "timeout": np.zeros(moved.shape) if timed_out is None else np.where(timed_out, p.timeout, 0.0),
    }


def total(terms: dict[str, np.ndarray]) -> np.ndarray:
    return sum(terms[k] for k in TERMS)
