"""The ``drl`` local planner: the trained ARENA policy, deployable in the generic local-planner node.

It loads a model file (``model_path``; empty = the shipped model in arena_planners/drl/models/)
with ``torch.load(weights_only=True)``, builds the same observation as training
(arena_planners.drl.observation: downsampled scan + subgoal distance and angle in the robot
frame), acts with the policy's mean (deterministic, as evaluation requires), keeps the GRU state
from step to step and clears it in ``reset()`` at every episode start. torch runs with a fixed
thread count (``num_threads``) so results do not depend on the machine's load.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from arena_planners.base import LocalPlanner, register
from arena_planners.drl.network import load_model
from arena_planners.drl.observation import action_to_command, observation_vector
from arena_sim.errors import ConfigError
from arena_sim.params import REPO_ROOT, param
from arena_sim.types import Observation, RobotParams

MODELS_DIR = Path(__file__).resolve().parent / "models"
DEFAULT_MODEL = MODELS_DIR / "arena_drl.pt"


@dataclass(frozen=True)
class DRLParams:
    model_path: str = param("", help="model file (absolute, or relative to the repository); empty: the shipped model")
    scan_size: int = param(0, 0, 4096, help="scan values the model must expect (0: whatever the model says)")
    num_threads: int = param(1, 1, 256, help="torch.set_num_threads for inference")


def resolve_model_path(model_path: str, default: Path = DEFAULT_MODEL) -> Path:
    """``model_path`` as given, or under the repository when it is relative and found only there;
    ``default`` (the planner's shipped model) when empty."""
    if not model_path:
        return default
    p = Path(model_path).expanduser()
    if not p.is_absolute() and not p.exists() and (REPO_ROOT / p).exists():
        p = REPO_ROOT / p
    return p


@register("drl")
class DRLPlanner(LocalPlanner):
    Params = DRLParams

    def __init__(self, robot: RobotParams, params: DRLParams | None = None):
        super().__init__(robot, params)
        torch.set_num_threads(self.params.num_threads)
        self.model_path = resolve_model_path(self.params.model_path)
        self.net, self.meta = load_model(self.model_path)
        self.scan_size = self.net.config.scan_size
        if self.params.scan_size and self.params.scan_size != self.scan_size:
            raise ConfigError(f"key 'scan_size' = {self.params.scan_size}: the model {self.model_path} "
                              f"expects {self.scan_size} scan values")
        if self.scan_size > robot.lidar_beams:
            raise ConfigError(f"{self.model_path}: the model expects {self.scan_size} scan values but the lidar "
                              f"has {robot.lidar_beams} beams (params/robot.yaml)")
        self.reset()

    def reset(self) -> None:
        """Clear the GRU memory: the next step starts a new episode."""
        self.h = self.net.initial_state(1)
        self.episode_start = torch.ones(1, dtype=torch.bool)

    def action(self, obs: Observation) -> np.ndarray:
        """The policy mean (normalised, (2,)) for ``obs``; advances the GRU state."""
        subgoal = obs.subgoal if obs.subgoal is not None else obs.goal
        x = observation_vector(obs.scan, obs.pose, subgoal, self.scan_size, obs.range_max)
        with torch.inference_mode():
            mean, _, self.h = self.net.step(torch.from_numpy(x).unsqueeze(0), self.h, self.episode_start)
        self.episode_start = torch.zeros(1, dtype=torch.bool)
        return mean[0].numpy().astype(np.float64)

    def compute(self, obs: Observation) -> tuple[float, float]:
        v, w = action_to_command(self.action(obs), self.robot.v_max, self.robot.w_max)
        return float(v), float(w)
