"""The ``cadrl`` local planner: the trained CADRL policy, deployable in the generic local-planner node.

It reads the other agents, not the lidar: ``needs_obstacles = True``, so the node feeds it from
/obstacles (PointCloud2 x, y, vx, vy, radius) and headless mode through the same codec round trip.
Its input is arena_planners.cadrl.observation's (subgoal, own speed and radius, the agents in
range sorted by distance); it acts with the policy's mean.

Two options keep the wall-blind policy off walls. With ``plan_tolerance`` it steers at the
farthest point of the local plan it can reach in a straight line without cutting the plan's
corners (arena_planners.cadrl.carrot). With ``hide_occluded`` it sees only the agents some lidar
beam reaches, as a detector on the robot would (arena_planners.cadrl.visibility); the scan serves
for that test alone.

The model file (``model_path``; empty = the shipped model in arena_planners/cadrl/models/) is
loaded weights-only; torch runs with a fixed thread count (``num_threads``) so results do not
depend on the machine's load.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from arena_planners.base import LocalPlanner, register
from arena_planners.cadrl.carrot import plan_carrot
from arena_planners.cadrl.network import CADRL_FORMAT
from arena_planners.cadrl.observation import agent_observation
from arena_planners.cadrl.visibility import visible_agents
from arena_planners.drl.network import load_model
from arena_planners.drl.observation import action_to_command
from arena_planners.drl.planner import resolve_model_path
from arena_sim.params import param
from arena_sim.types import Observation, RobotParams

MODELS_DIR = Path(__file__).resolve().parent / "models"
DEFAULT_MODEL = MODELS_DIR / "cadrl.pt"


@dataclass(frozen=True)
class CadrlParams:
    model_path: str = param("", help="model file (absolute, or relative to the repository); empty: the shipped model")
    num_threads: int = param(1, 1, 256, help="torch.set_num_threads for inference")
    plan_tolerance: float = param(0.0, 0.0, 10.0, help="m: steer at the farthest local-plan vertex whose straight "
                                  "line stays this close to the plan (arena_planners.cadrl.carrot); 0: at the subgoal")
    hide_occluded: bool = param(False, help="leave out agents no lidar beam reaches (arena_planners.cadrl.visibility); "
                                "false: every agent in range, also behind walls")


@register("cadrl")
class CadrlPlanner(LocalPlanner):
    Params = CadrlParams
    needs_obstacles = True

    def __init__(self, robot: RobotParams, params: CadrlParams | None = None):
        super().__init__(robot, params)
        torch.set_num_threads(self.params.num_threads)
        self.model_path = resolve_model_path(self.params.model_path, DEFAULT_MODEL)
        self.net, self.meta = load_model(self.model_path, expect=CADRL_FORMAT)
        self._h = self.net.initial_state(1)
        self._starts = torch.zeros(1, dtype=torch.bool)

    def reset(self) -> None:
        """Nothing to forget: CADRL acts on the present state alone."""

    def action(self, obs: Observation) -> np.ndarray:
        """The policy mean (normalised, (2,)) for ``obs``."""
        c = self.net.config
        subgoal = obs.subgoal if obs.subgoal is not None else obs.goal
        if self.params.plan_tolerance > 0.0 and obs.local_plan is not None:
            subgoal = plan_carrot(obs.pose[:2], obs.local_plan, self.params.plan_tolerance)
        agents = obs.obstacles if obs.obstacles is not None else np.zeros((0, 5))
        if self.params.hide_occluded and len(agents):
            agents = agents[visible_agents(obs.pose, agents, obs.scan, obs.angle_min, obs.angle_increment,
                                           obs.range_max)]
        x = agent_observation(obs.pose, obs.velocity, subgoal, agents, None, self.robot.radius, c.max_agents,
                              c.sense_range)
        with torch.inference_mode():
            mean, _, _ = self.net.step(torch.from_numpy(x).unsqueeze(0), self._h, self._starts)
        return mean[0].numpy().astype(np.float64)

    def compute(self, obs: Observation) -> tuple[float, float]:
        v, w = action_to_command(self.action(obs), self.robot.v_max, self.robot.w_max)
        return float(v), float(w)
