"""PPO with recurrent rollouts over a batched environment (CleanRL style, top to bottom).

One forward pass per control step for all N worlds collects a rollout of T steps and keeps the GRU
state before every step. For the update the rollout is cut into sequences of at most
``sequence_length`` steps that never cross an episode start (an episode's first step begins a new
sequence with a zero state; any other sequence begins with the state stored during the rollout),
padded to equal length and masked, so each minibatch is one fused GRU pass over many short
sequences (``sequence_length = rollout_steps`` gives full truncated BPTT). Advantages by GAE; a time
limit (truncation) bootstraps from the value of the final observation instead of counting as a
terminal state. The paper's values are the defaults (params/drl_train.yaml, section ``ppo``).

The environment is any vector env with the interface of ``arena_planners.training.env.ArenaVectorEnv``:
``reset(seed) -> (obs (N, D), info)``, ``step(actions (N, 2) in [-1, 1]) -> (obs, reward,
terminated, truncated, info)`` with same-step autoreset (``info["final_obs"]`` holds the last
observation of the worlds that just finished).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from arena_planners.drl.network import ActorCritic
from arena_sim.params import param


@dataclass(frozen=True)
class PPOParams:
    gamma: float = param(0.9, 0.0, 1.0, help="discount factor (paper: 0.9)")
    gae_lambda: float = param(0.95, 0.0, 1.0, help="GAE trade-off between bias and variance (paper: 0.95)")
    learning_rate: float = param(2.5e-4, 0.0, 1.0, help="Adam learning rate (paper: 0.00025)")
    anneal_lr: bool = param(False, help="decay the learning rate linearly to 0 over total_steps")
    adam_eps: float = param(1e-5, 0.0, 1.0, help="Adam epsilon")
    clip_coef: float = param(0.2, 0.0, 10.0, help="PPO clip range for ratio and value (paper: 0.2)")
    clip_vloss: bool = param(True, help="clip the value loss as the policy ratio")
    max_grad_norm: float = param(0.5, 0.0, 100.0, help="gradient norm clipping (paper: 0.5)")
    num_worlds: int = param(64, 1, 4096, help="parallel worlds (the paper's batch size 64)")
    rollout_steps: int = param(128, 1, 100000, help="control steps per world per rollout (T)")
    minibatch_size: int = param(2048, 1, 10**7, help="samples per minibatch (num_worlds * rollout_steps must be a multiple)")
    sequence_length: int = param(16, 1, 100000, help="longest GRU training sequence [steps] (BPTT length)")
    update_epochs: int = param(4, 1, 100, help="passes over a rollout")
    ent_coef: float = param(0.0, 0.0, 10.0, help="entropy bonus coefficient")
    vf_coef: float = param(0.5, 0.0, 100.0, help="value loss coefficient")
    norm_adv: bool = param(True, help="normalise advantages per minibatch")
    target_kl: float = param(0.0, 0.0, 10.0, help="stop an update's epochs early above this KL (0 = never)")
    total_steps: int = param(20_000_000, 1, 10**12, help="environment steps (all worlds) to train for")

    def __post_init__(self):
        batch = self.num_worlds * self.rollout_steps
        if batch % self.minibatch_size:
            raise ValueError(f"minibatch_size ({self.minibatch_size}) must divide num_worlds * rollout_steps ({batch})")
        if self.sequence_length > self.rollout_steps:
            raise ValueError(f"sequence_length ({self.sequence_length}) must be <= rollout_steps ({self.rollout_steps})")

    @property
    def batch_size(self) -> int:
        return self.num_worlds * self.rollout_steps


class PPO:
    """Holds the network, the optimiser, the rollout storage and the live state of the worlds."""

    def __init__(self, params: PPOParams, net: ActorCritic, seed: int = 0):
        self.p = params
        self.net = net
        self.optimizer = torch.optim.Adam(net.parameters(), lr=params.learning_rate, eps=params.adam_eps)
        self.gen = torch.Generator().manual_seed(int(seed))
        t, n, d = params.rollout_steps, params.num_worlds, net.config.obs_size
        self.obs = torch.zeros(t, n, d)
        self.actions = torch.zeros(t, n, 2)
        self.logprobs = torch.zeros(t, n)
        self.rewards = torch.zeros(t, n)
        self.starts = torch.zeros(t, n, dtype=torch.bool)
        self.values = torch.zeros(t, n)
        self.hiddens = torch.zeros(t, n, net.config.memory_size)  # GRU state before each step
        # Live state between rollouts: next observation, GRU state, "an episode starts here".
        self.next_obs = torch.zeros(n, d)
        self.next_h = net.initial_state(n)
        self.next_start = torch.ones(n, dtype=torch.bool)
        self.global_step = 0
        self.updates = 0

    def begin(self, obs: np.ndarray) -> None:
        """Start from freshly reset worlds."""
        self.next_obs = torch.as_tensor(obs, dtype=torch.float32)
        self.next_h = self.net.initial_state(self.p.num_worlds)
        self.next_start = torch.ones(self.p.num_worlds, dtype=torch.bool)

    # -- rollout -------------------------------------------------------------------------------
    @torch.no_grad()
    def collect(self, envs, on_step=None) -> dict:
        """Fill the buffers with T steps of all worlds. ``on_step(reward, terminated, truncated, info)``
        is called after every env step with the env's own reward (episode bookkeeping). Returns timing."""
        net, p = self.net, self.p
        t_env = 0.0
        for t in range(p.rollout_steps):
            self.obs[t] = self.next_obs
            self.starts[t] = self.next_start
            self.hiddens[t] = self.next_h
            mean, value, h = net.step(self.next_obs, self.next_h, self.next_start)
            std = net.actor_log_std.exp()
            action = mean + std * torch.randn(mean.shape, generator=self.gen)
            self.actions[t] = action
            self.logprobs[t] = net.distribution(mean).log_prob(action).sum(-1)
            self.values[t] = value
            t0 = time.perf_counter()
            obs, reward, term, trunc, info = envs.step(action.numpy())
            t_env += time.perf_counter() - t0
            if on_step is not None:
                on_step(reward, term, trunc, info)
            reward = torch.as_tensor(reward, dtype=torch.float32)
            if trunc.any():
                # A time limit is not a terminal state: bootstrap from the final observation.
                idx = torch.as_tensor(np.flatnonzero(trunc & ~term))
                if idx.numel():
                    final = torch.as_tensor(info["final_obs"][idx.numpy()], dtype=torch.float32)
                    _, v_final, _ = net.step(final, h[idx], torch.zeros(idx.numel(), dtype=torch.bool))
                    reward[idx] += p.gamma * v_final
            self.rewards[t] = reward
            self.next_obs = torch.as_tensor(obs, dtype=torch.float32)
            self.next_h = h
            self.next_start = torch.as_tensor(term | trunc)
        self.global_step += p.batch_size
        return {"env_time": t_env}

    @torch.no_grad()
    def advantages(self) -> tuple[torch.Tensor, torch.Tensor]:
        """GAE(lambda) advantages and returns (T, N); an episode start at t+1 cuts the trace at t."""
        p = self.p
        _, next_value, _ = self.net.step(self.next_obs, self.next_h, self.next_start)
        adv = torch.zeros_like(self.rewards)
        last = torch.zeros(p.num_worlds)
        for t in reversed(range(p.rollout_steps)):
            if t == p.rollout_steps - 1:
                nonterminal, nv = (~self.next_start).float(), next_value
            else:
                nonterminal, nv = (~self.starts[t + 1]).float(), self.values[t + 1]
            delta = self.rewards[t] + p.gamma * nv * nonterminal - self.values[t]
            last = delta + p.gamma * p.gae_lambda * nonterminal * last
            adv[t] = last
        return adv, adv + self.values

    # -- update --------------------------------------------------------------------------------
    def sequences(self) -> dict[str, torch.Tensor]:
        """Cut the rollout into padded sequences: every tensor (L, S, ...), plus ``mask`` and ``h0`` (S, H).

        A sequence begins at every episode start and every ``sequence_length`` steps; it never
        crosses an episode start, so the only state reset inside a sequence is at its first step.
        """
        p = self.p
        t_idx = torch.arange(p.rollout_steps).unsqueeze(1).expand(-1, p.num_worlds)
        begin = self.starts | (t_idx % p.sequence_length == 0)
        # Number the sequences world by world (column-major), and each step's place in its sequence.
        begin_wt = begin.T.reshape(-1)  # (N*T,) world-major
        seq_id = torch.cumsum(begin_wt.long(), 0) - 1
        first = torch.nonzero(begin_wt).flatten()
        pos = torch.arange(begin_wt.numel()) - first[seq_id]
        n_seq, length = int(first.numel()), p.sequence_length
        out = {"mask": torch.zeros(length, n_seq, dtype=torch.bool)}
        out["mask"][pos, seq_id] = True
        for name in ("obs", "actions", "logprobs", "values", "starts"):
            src = getattr(self, name).transpose(0, 1).reshape(p.num_worlds * p.rollout_steps, *getattr(self, name).shape[2:])
            dst = torch.zeros((length, n_seq) + src.shape[1:], dtype=src.dtype)
            dst[pos, seq_id] = src
            out[name] = dst
        for name, src_tn in (("advantages", self._adv), ("returns", self._ret)):
            dst = torch.zeros(length, n_seq)
            dst[pos, seq_id] = src_tn.T.reshape(-1)
            out[name] = dst
        out["h0"] = self.hiddens.transpose(0, 1).reshape(-1, self.net.config.memory_size)[first]
        return out

    def update(self, progress: float = 0.0) -> dict:
        """PPO epochs over the rollout; each minibatch is a random set of whole sequences."""
        p, net = self.p, self.net
        if p.anneal_lr:
            self.optimizer.param_groups[0]["lr"] = p.learning_rate * max(0.0, 1.0 - progress)
        self._adv, self._ret = self.advantages()
        seq = self.sequences()
        seq["inputs"] = net.features(seq["obs"])  # no parameters in it: once per update
        n_seq = seq["h0"].shape[0]
        n_mb = p.batch_size // p.minibatch_size
        clipfracs, kls = [], []
        pg_loss = v_loss = entropy = torch.tensor(0.0)
        for _ in range(p.update_epochs):
            perm = torch.randperm(n_seq, generator=self.gen)
            for mb in torch.tensor_split(perm, n_mb):
                m = seq["mask"][:, mb]
                mean, value, _ = net.sequence_of_inputs(seq["inputs"][:, mb], seq["h0"][mb], seq["starts"][:, mb])
                dist = net.distribution(mean[m])
                logprob = dist.log_prob(seq["actions"][:, mb][m]).sum(-1)
                logratio = logprob - seq["logprobs"][:, mb][m]
                ratio = logratio.exp()
                with torch.no_grad():
                    kls.append(((ratio - 1) - logratio).mean().item())
                    clipfracs.append(((ratio - 1.0).abs() > p.clip_coef).float().mean().item())
                a = seq["advantages"][:, mb][m]
                if p.norm_adv:
                    a = (a - a.mean()) / (a.std() + 1e-8)
                pg_loss = torch.max(-a * ratio, -a * ratio.clamp(1 - p.clip_coef, 1 + p.clip_coef)).mean()
                v, r = value[m], seq["returns"][:, mb][m]
                if p.clip_vloss:
                    v_old = seq["values"][:, mb][m]
                    v_clipped = v_old + (v - v_old).clamp(-p.clip_coef, p.clip_coef)
                    v_loss = 0.5 * torch.max((v - r) ** 2, (v_clipped - r) ** 2).mean()
                else:
                    v_loss = 0.5 * ((v - r) ** 2).mean()
                entropy = dist.entropy().sum(-1).mean()
                loss = pg_loss - p.ent_coef * entropy + p.vf_coef * v_loss
                self.optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(net.parameters(), p.max_grad_norm)
                self.optimizer.step()
            if p.target_kl > 0 and np.mean(kls[-n_mb:]) > p.target_kl:
                break
        self.updates += 1
        returns, values = self._ret, self.values
        var_y = returns.var().item()
        explained = float("nan") if var_y == 0 else 1.0 - (returns - values).var().item() / var_y
        return {"pg_loss": pg_loss.item(), "v_loss": v_loss.item(), "entropy": entropy.item(),
                "approx_kl": float(np.mean(kls)), "clipfrac": float(np.mean(clipfracs)),
                "explained_variance": explained, "lr": self.optimizer.param_groups[0]["lr"]}

    # -- checkpointing (plain types and tensors only: loads with weights_only=True) -------------
    def state_dict(self) -> dict:
        return {"optimizer": self.optimizer.state_dict(), "generator": self.gen.get_state(),
                "global_step": self.global_step, "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        self.optimizer.load_state_dict(state["optimizer"])
        for group in self.optimizer.param_groups:  # the config's rate (same as saved unless changed on resume)
            group["lr"] = self.p.learning_rate
        self.gen.set_state(state["generator"])
        self.global_step = int(state["global_step"])
        self.updates = int(state["updates"])
