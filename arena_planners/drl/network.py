"""The ARENA actor-critic: two fully connected layers, a GRU memory, Gaussian policy and value heads.

Input is one observation vector per world, in physical units (see arena_planners.drl.observation):
``[scan_0 .. scan_{S-1} (m, clipped to range_max), subgoal distance (m), subgoal angle (rad, robot
frame)]``. The network normalises it itself (scan / range_max, log1p distance, sin/cos angle) so a
saved model carries everything needed to act. The policy is a diagonal Gaussian over the
*normalised* action in [-1, 1]^2 (v and w are scaled at the environment boundary); its mean is the
deterministic action used at deployment.

Models are saved as a plain dict of tensors and numbers (``save_model``) and loaded with
``torch.load(..., weights_only=True)`` (``load_model``), so a checkpoint can never run code.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from arena_sim.errors import ConfigError

MODEL_FORMAT = "arena.drl/1"


@dataclass(frozen=True)
class NetworkConfig:
    """Shape of the network; stored inside every model file."""

    scan_size: int = 344  # downsampled beams S
    range_max: float = 3.5  # m, scan normalisation
    fc_size: int = 128  # width of the two fully connected layers
    memory_size: int = 64  # GRU hidden size
    log_std_init: float = -0.5  # initial log std of the normalised action

    @property
    def obs_size(self) -> int:
        return self.scan_size + 2


def _layer(layer: nn.Linear, std: float = math.sqrt(2.0)) -> nn.Linear:
    # Orthogonal init as in CleanRL / the PPO implementation details.
    nn.init.orthogonal_(layer.weight, std)
    nn.init.constant_(layer.bias, 0.0)
    return layer


class ActorCritic(nn.Module):
    """FC -> FC -> GRU -> (policy mean, value); a state-independent log std."""

    FORMAT = MODEL_FORMAT

    def __init__(self, config: NetworkConfig = NetworkConfig()):
        super().__init__()
        self.config = config
        s, f, m = config.scan_size, config.fc_size, config.memory_size
        self.body = nn.Sequential(_layer(nn.Linear(s + 3, f)), nn.ReLU(), _layer(nn.Linear(f, f)), nn.ReLU())
        self.memory = nn.GRU(f, m)
        for name, p in self.memory.named_parameters():
            if "weight" in name:
                nn.init.orthogonal_(p, 1.0)
            else:
                nn.init.constant_(p, 0.0)
        self.actor_mean = _layer(nn.Linear(m, 2), 0.01)
        self.actor_log_std = nn.Parameter(torch.full((2,), float(config.log_std_init)))
        self.critic = _layer(nn.Linear(m, 1), 1.0)

    # -- features ------------------------------------------------------------------------------
    def features(self, obs: torch.Tensor) -> torch.Tensor:
        """(..., S + 2) physical observation -> (..., S + 3) normalised network input."""
        s = self.config.scan_size
        scan = obs[..., :s] / self.config.range_max
        dist = torch.log1p(obs[..., s:s + 1].clamp(min=0.0))
        ang = obs[..., s + 1:s + 2]
        return torch.cat([scan, dist, torch.sin(ang), torch.cos(ang)], dim=-1)

    def initial_state(self, n: int) -> torch.Tensor:
        """Zero GRU state for ``n`` worlds, shape (n, memory_size)."""
        return torch.zeros(n, self.config.memory_size)

    # -- recurrent passes ----------------------------------------------------------------------
    def sequence(self, obs: torch.Tensor, h0: torch.Tensor, starts: torch.Tensor):
        """Run T steps for B worlds.

        obs (T, B, S+2); h0 (B, H) state before step 0; starts (T, B) bool, True where an episode
        begins at that step (its state is zeroed first). Returns mean (T, B, 2), value (T, B),
        and the state after the last step (B, H).
        """
        return self.sequence_of_inputs(self.features(obs), h0, starts)

    def sequence_of_inputs(self, inputs: torch.Tensor, h0: torch.Tensor, starts: torch.Tensor):
        """``sequence`` from normalised inputs ``features(obs)`` (T, B, S+3): the PPO update
        normalises a rollout once instead of once per minibatch and epoch."""
        x = self.body(inputs)
        keep = (~starts).to(x.dtype).unsqueeze(-1)  # (T, B, 1)
        # The GRU runs fused between the steps where some episode restarts; at such a step the
        # restarting worlds' state is zeroed. Same result as a per-step loop, far fewer calls.
        cuts = torch.nonzero(starts.any(dim=1)).flatten().tolist()
        bounds = sorted(set([0] + cuts + [x.shape[0]]))
        h = h0.unsqueeze(0)
        outs = []
        for a, b in zip(bounds[:-1], bounds[1:]):
            h = h * keep[a].unsqueeze(0)
            out, h = self.memory(x[a:b], h)
            outs.append(out)
        y = torch.cat(outs, dim=0)
        return self.actor_mean(y), self.critic(y).squeeze(-1), h.squeeze(0)

    def step(self, obs: torch.Tensor, h: torch.Tensor, starts: torch.Tensor):
        """One step for N worlds: obs (N, S+2), h (N, H), starts (N,) -> mean (N, 2), value (N,), h'.

        The same numbers as ``sequence`` over one step, with the GRU's own weights in one
        ``torch.gru_cell`` call (the cell nn.GRUCell runs), which skips nn.GRU's sequence set-up:
        this runs every control step of training and deployment.
        """
        x = self.body(self.features(obs))
        h = h * (~starts).to(x.dtype).unsqueeze(-1)
        m = self.memory
        h = torch.gru_cell(x, h, m.weight_ih_l0, m.weight_hh_l0, m.bias_ih_l0, m.bias_hh_l0)
        return self.actor_mean(h), self.critic(h).squeeze(-1), h

    def distribution(self, mean: torch.Tensor) -> torch.distributions.Normal:
        # No argument checks: they cost more than the log-prob itself at 64 worlds per step.
        return torch.distributions.Normal(mean, self.actor_log_std.exp().expand_as(mean), validate_args=False)


# -- model files ---------------------------------------------------------------------------------
# format -> (config class, network class, the planner's name in messages). The learned planners'
# networks register here, so one loader reads and checks any of their model files.
NETWORKS: dict[str, tuple[type, type, str]] = {}


def register_network(fmt: str, config_cls: type, net_cls: type, label: str) -> None:
    NETWORKS[fmt] = (config_cls, net_cls, label)


def save_model(path: str | Path, net: nn.Module, meta: dict | None = None) -> None:
    """Write the weights and the network config (plain types only) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(model_dict(net, meta), path)


def load_model(path: str | Path, expect: str = MODEL_FORMAT) -> tuple[nn.Module, dict]:
    """Load a model file written by ``save_model`` (or a training checkpoint) of format ``expect``.

    Returns (network in eval mode, meta). Raises ConfigError on a missing, unreadable or foreign
    file, or a model of another planner, naming the path.
    """
    path = Path(path)
    label = NETWORKS[expect][2]
    if not path.is_file():
        raise ConfigError(f"{path}: {label} model file not found")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - any unpickling failure is a bad file for the user
        raise ConfigError(f"{path}: {_load_failure(path, e, label)}") from None
    if isinstance(data, dict) and "model" in data and isinstance(data["model"], dict):
        data = data["model"]  # a training checkpoint holds the model under "model"
    fmt = data.get("format") if isinstance(data, dict) else None
    if fmt != expect:
        other = f", it is a {NETWORKS[fmt][2]} model" if fmt in NETWORKS else ""
        raise ConfigError(f"{path}: not a {label} model file (expected format '{expect}'{other})")
    config_cls, net_cls, _ = NETWORKS[fmt]
    try:
        net = net_cls(config_cls(**data["config"]))
        net.load_state_dict(data["state_dict"])
    except (TypeError, KeyError, RuntimeError) as e:
        raise ConfigError(f"{path}: {label} model does not match the network ({_mismatch(e)})") from None
    net.eval()
    return net, dict(data.get("meta", {}))


def _mismatch(e: Exception) -> str:
    """The first thing that differs between a model file and the network, in whole words."""
    import re
    text = str(e)
    for pattern, say in ((r"size mismatch for ([\w.]+)", "the shape of {} differs"),
                         (r"Missing key\(s\) in state_dict: \"([\w.]+)\"", "{} is missing"),
                         (r"Unexpected key\(s\) in state_dict: \"([\w.]+)\"", "{} is not in the network"),
                         (r"unexpected keyword argument '(\w+)'", "config key '{}' is unknown"),
                         (r"missing \d+ required positional argument", "its config lacks a key")):
        m = re.search(pattern, text)
        if m:
            return say.format(*m.groups())
    return f"{type(e).__name__} while loading its weights"


def _load_failure(path: Path, e: Exception, label: str = "DRL") -> str:
    """What a file torch could not load is not, in one line of our words (torch's own message
    is many lines long and advises unsafe loading, which this project never does)."""
    import zipfile
    text = str(e)
    if isinstance(e, (EOFError, OSError)) or path.stat().st_size == 0:
        return f"not a {label} model file (empty, cut short or unreadable)"
    if not zipfile.is_zipfile(path):  # torch.save writes a zip archive
        return f"not a {label} model file (not a file written by torch.save; is it the right path?)"
    if "Weights only load failed" in text or "weights_only" in text:
        return (f"not a weights-only {label} model: it holds Python objects beyond tensors, and such a file "
                "could run code when loaded, so it is refused")
    return f"not a {label} model file (torch could not read its archive)"


def model_dict(net: nn.Module, meta: dict | None = None) -> dict:
    """The dict ``save_model`` writes, for embedding in a training checkpoint."""
    return {"format": net.FORMAT, "config": asdict(net.config), "meta": dict(meta or {}),
            "state_dict": {k: v.detach().clone() for k, v in net.state_dict().items()}}


def to_tensor(x: np.ndarray) -> torch.Tensor:
    return torch.as_tensor(np.asarray(x, dtype=np.float32))


register_network(MODEL_FORMAT, NetworkConfig, ActorCritic, "DRL")
