"""The CADRL actor-critic: a GRU reads the agents one by one (farthest first), its last state joins
the robot's own state, two fully connected layers give a Gaussian policy and a value.

GA3C-CADRL (Everett et al. 2018) reads the other agents with an LSTM so that any number of them
fits; a GRU does the same with fewer weights. Padding slots (no agent) leave the state unchanged.
The policy is feed-forward in time (CADRL has no memory across steps); the trainer's recurrent
interface is kept with a one-number state that passes through untouched, so the same PPO trains
both learned planners.

The action is continuous, as ARENA's: a diagonal Gaussian over the normalised (v, w) in [-1, 1]^2,
scaled to the robot's limits from params/robot.yaml at the boundary. GA3C-CADRL's discrete set
(11 heading changes x 3 speeds) suits its holonomic-like agents that turn on the spot each step;
our differential-drive robot has acceleration limits, and one policy form keeps the trainer and
the evaluation identical for the two learned planners.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from arena_planners.cadrl.observation import AGENT_SIZE, SELF_SIZE, obs_size
from arena_planners.drl.network import _layer, register_network

CADRL_FORMAT = "arena.cadrl/1"


@dataclass(frozen=True)
class CadrlConfig:
    """Shape of the network; stored inside every model file."""

    max_agents: int = 20  # agent slots K
    sense_range: float = 6.0  # m: agents farther away are not seen (and normalise positions)
    agent_size: int = 64  # GRU hidden size of the agent reader
    fc_size: int = 128  # width of the two fully connected layers
    log_std_init: float = -0.5
    memory_size: int = 1  # the trainer's per-step state: unused, CADRL is memoryless in time

    @property
    def obs_size(self) -> int:
        return obs_size(self.max_agents)


class CadrlNetwork(nn.Module):
    """GRU over agents -> [own state, agent summary] -> FC -> FC -> (policy mean, value)."""

    FORMAT = CADRL_FORMAT

    def __init__(self, config: CadrlConfig = CadrlConfig()):
        super().__init__()
        self.config = config
        a, f = config.agent_size, config.fc_size
        self.reader = nn.GRUCell(AGENT_SIZE, a)
        for name, p in self.reader.named_parameters():
            nn.init.orthogonal_(p, 1.0) if "weight" in name else nn.init.constant_(p, 0.0)
        own = SELF_SIZE + 1  # distance, sin, cos of the angle, v, w, radius
        self.body = nn.Sequential(_layer(nn.Linear(own + a, f)), nn.ReLU(), _layer(nn.Linear(f, f)), nn.ReLU())
        self.actor_mean = _layer(nn.Linear(f, 2), 0.01)
        self.actor_log_std = nn.Parameter(torch.full((2,), float(config.log_std_init)))
        self.critic = _layer(nn.Linear(f, 1), 1.0)

    def features(self, obs: torch.Tensor) -> torch.Tensor:
        """(..., obs_size) physical observation -> (..., 1 + own + K * 7) normalised input (the
        first value is the agent count, kept for the mask)."""
        r = self.config.sense_range
        dist = torch.log1p(obs[..., 0:1].clamp(min=0.0))
        ang = obs[..., 1:2]
        own = torch.cat([dist, torch.sin(ang), torch.cos(ang), obs[..., 2:SELF_SIZE]], dim=-1)
        count = obs[..., SELF_SIZE:SELF_SIZE + 1]
        agents = obs[..., SELF_SIZE + 1:].unflatten(-1, (self.config.max_agents, AGENT_SIZE))
        scale = agents.new_tensor([1 / r, 1 / r, 1.0, 1.0, 1.0, 1 / r, 1.0])
        return torch.cat([count, own, (agents * scale).flatten(-2)], dim=-1)

    def initial_state(self, n: int) -> torch.Tensor:
        return torch.zeros(n, self.config.memory_size)

    def _heads(self, inputs: torch.Tensor):
        """(N, F) normalised inputs -> mean (N, 2), value (N,)."""
        K = self.config.max_agents
        count = inputs[:, 0]
        own = inputs[:, 1:SELF_SIZE + 2]
        agents = inputs[:, SELF_SIZE + 2:].unflatten(-1, (K, AGENT_SIZE))
        h = inputs.new_zeros(inputs.shape[0], self.config.agent_size)
        first = (K - count).clamp(0, K)  # slot index of the first (farthest) real agent
        start = int(first.min().item()) if inputs.shape[0] else K
        for k in range(start, K):
            real = (k >= first).unsqueeze(-1)
            h = torch.where(real, self.reader(agents[:, k], h), h)
        y = self.body(torch.cat([own, h], dim=-1))
        return self.actor_mean(y), self.critic(y).squeeze(-1)

    def sequence(self, obs: torch.Tensor, h0: torch.Tensor, starts: torch.Tensor):
        return self.sequence_of_inputs(self.features(obs), h0, starts)

    def sequence_of_inputs(self, inputs: torch.Tensor, h0: torch.Tensor, starts: torch.Tensor):
        """(T, B, F) -> mean (T, B, 2), value (T, B), and ``h0`` unchanged (no memory in time)."""
        t, b = inputs.shape[:2]
        mean, value = self._heads(inputs.reshape(t * b, -1))
        return mean.reshape(t, b, 2), value.reshape(t, b), h0

    def step(self, obs: torch.Tensor, h: torch.Tensor, starts: torch.Tensor):
        mean, value = self._heads(self.features(obs))
        return mean, value, h

    def distribution(self, mean: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(mean, self.actor_log_std.exp().expand_as(mean), validate_args=False)


register_network(CADRL_FORMAT, CadrlConfig, CadrlNetwork, "CADRL")
