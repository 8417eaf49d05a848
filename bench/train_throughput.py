"""End-to-end training throughput: our PPO+GRU trainer vs stable-baselines3 on the same environment.

All three train on one ``ArenaVectorEnv`` setup (same worlds from the same seed, the same
curriculum stage held fixed, 64 worlds), with the same rollout length, minibatch size, epochs and
memory size (our GRU hidden size = RecurrentPPO's LSTM hidden size), torch on one thread each:
- ``arena``: arena_planners.drl.ppo (collect: batched simulator + one forward pass per step for all
  worlds; update: recurrent PPO over sequences),
- ``sb3_ppo``: stable-baselines3 PPO with an MLP policy (no memory),
- ``sb3_recurrent_ppo``: sb3-contrib RecurrentPPO (LSTM).
SB3 steps the same vector env through a thin VecEnv adapter (no per-world Python on our side).
env-steps/s count simulation + inference + updates of one rollout+update cycle. The trainers take
turns, one cycle each per round (the order rotating), after one warm-up cycle each, so a change
in the machine's load hits all of them alike (this machine is shared and noisy); each ratio is the
median over rounds of the ratio within the round. Last line:
``RESULT train_env_steps_per_s=<n> steps/s``.

    .venv/bin/python bench/train_throughput.py [--repeats 7] [--stage 3] [--skip-sb3]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from arena_planners.drl.network import ActorCritic, NetworkConfig
from arena_planners.drl.ppo import PPO
from arena_planners.drl.train import DEFAULT_CONFIG, load_config
from arena_planners.training.curriculum import Curriculum
from arena_planners.training.env import ArenaVectorEnv
from arena_sim.types import RobotParams


def make_env(cfg, stage, seed):
    env = ArenaVectorEnv(cfg.ppo.num_worlds, cfg.env, cfg.worlds, cfg.reward, stage=stage)
    env.reset(seed=seed)
    return env


def arena_trainer(cfg, stage, seed):
    """One rollout+update cycle of our trainer per call."""
    robot = RobotParams.load()
    torch.manual_seed(seed)
    net = ActorCritic(NetworkConfig(scan_size=cfg.env.scan_size, range_max=robot.lidar_range_max,
                                    fc_size=cfg.train.network_fc_size, memory_size=cfg.train.network_memory_size))
    ppo = PPO(cfg.ppo, net, seed=seed)
    env = make_env(cfg, stage, seed)
    ppo.begin(env.core.observations())

    def cycle():
        ppo.collect(env)
        ppo.update()
    return cycle


class ArenaSB3VecEnv:
    """stable-baselines3 VecEnv over ArenaVectorEnv (built lazily so SB3 stays optional)."""

    @staticmethod
    def build(env: ArenaVectorEnv):
        from stable_baselines3.common.vec_env.base_vec_env import VecEnv

        class _Vec(VecEnv):
            def __init__(self):
                super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
                self._obs = env.core.observations()

            def reset(self):
                return self._obs

            def step_async(self, actions):
                self._actions = actions

            def step_wait(self):
                obs, rew, term, trunc, info = env.step(self._actions)
                done = term | trunc
                infos = [{} for _ in range(env.num_envs)]
                for i in np.flatnonzero(done):
                    infos[i]["terminal_observation"] = info["final_obs"][i]
                    infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                self._obs = obs
                return obs, rew, done, infos

            def close(self):
                env.close()

            def get_attr(self, attr_name, indices=None):
                return [getattr(env, attr_name)] * len(self._get_indices(indices))

            def set_attr(self, attr_name, value, indices=None):
                setattr(env, attr_name, value)

            def env_method(self, method_name, *args, indices=None, **kwargs):
                return [getattr(env, method_name)(*args, **kwargs)] * len(self._get_indices(indices))

            def env_is_wrapped(self, wrapper_class, indices=None):
                return [False] * len(self._get_indices(indices))

        return _Vec()


def sb3_trainer(cfg, stage, seed, recurrent: bool):
    """One rollout+update cycle of an SB3 trainer per call (``learn`` over one batch)."""
    p = cfg.ppo
    venv = ArenaSB3VecEnv.build(make_env(cfg, stage, seed))
    common = dict(n_steps=p.rollout_steps, batch_size=p.minibatch_size, n_epochs=p.update_epochs, gamma=p.gamma,
                  gae_lambda=p.gae_lambda, learning_rate=p.learning_rate, clip_range=p.clip_coef,
                  max_grad_norm=p.max_grad_norm, ent_coef=p.ent_coef, vf_coef=p.vf_coef, seed=seed, device="cpu",
                  verbose=0)
    arch = [cfg.train.network_fc_size, cfg.train.network_fc_size]
    if recurrent:
        from sb3_contrib import RecurrentPPO
        model = RecurrentPPO("MlpLstmPolicy", venv, policy_kwargs=dict(
            lstm_hidden_size=cfg.train.network_memory_size, n_lstm_layers=1, net_arch=arch), **common)
    else:
        from stable_baselines3 import PPO as SB3PPO
        model = SB3PPO("MlpPolicy", venv, policy_kwargs=dict(net_arch=arch), **common)

    def cycle():
        model.learn(total_timesteps=p.batch_size, reset_num_timesteps=False)
    return cycle


def run_rounds(trainers: dict, batch: int, rounds: int) -> dict[str, list[float]]:
    """env-steps/s of every trainer in every round (one cycle each, the order rotating per round)."""
    names = list(trainers)
    for name in names:  # warm-up: compiles, fills caches
        trainers[name]()
    rates = {name: [] for name in names}
    for r in range(rounds):
        for name in names[r % len(names):] + names[:r % len(names)]:
            t0 = time.perf_counter()
            trainers[name]()
            rates[name].append(batch / (time.perf_counter() - t0))
    return rates


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(DEFAULT_CONFIG))
    ap.add_argument("--repeats", type=int, default=7, help="rounds (one cycle of every trainer each)")
    ap.add_argument("--stage", type=int, default=3, help="curriculum stage held fixed during the benchmark")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-sb3", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = load_config(args.config)
    cur = Curriculum(cfg.curriculum)
    cur.index = min(args.stage, cur.n_stages - 1)
    stage = cur.stage
    p = cfg.ppo
    print(f"{p.num_worlds} worlds, rollout {p.rollout_steps}, minibatch {p.minibatch_size}, {p.update_epochs} epochs, "
          f"memory {cfg.train.network_memory_size}; stage {stage.index}: {stage.obstacles} obstacles at "
          f"{stage.speed} m/s, {stage.boxes} boxes, up to {stage.walls} walls; subgoal {cfg.env.subgoal}")
    trainers = {"arena": arena_trainer(cfg, stage, args.seed)}
    if not args.skip_sb3:
        trainers["sb3_ppo"] = sb3_trainer(cfg, stage, args.seed, recurrent=False)
        trainers["sb3_recurrent_ppo"] = sb3_trainer(cfg, stage, args.seed, recurrent=True)
    rates = run_rounds(trainers, p.batch_size, args.repeats)
    labels = {"arena": "arena PPO+GRU", "sb3_ppo": "sb3_ppo", "sb3_recurrent_ppo": "sb3_recurrent_ppo"}
    for name, r in rates.items():
        print(f"{labels[name]:20s} {statistics.median(r):8.0f} env-steps/s  (rounds: {', '.join(f'{x:.0f}' for x in r)})")
    for name, label in (("sb3_ppo", "sb3 PPO (MLP)     "), ("sb3_recurrent_ppo", "sb3 RecurrentPPO  ")):
        if name in rates:
            within = [a / b for a, b in zip(rates["arena"], rates[name])]
            print(f"ratio arena / {label} {statistics.median(within):.2f}x  "
                  f"(rounds: {', '.join(f'{x:.2f}' for x in within)})")
    print(f"RESULT train_env_steps_per_s={statistics.median(rates['arena']):.0f} steps/s")


if __name__ == "__main__":
    main()
