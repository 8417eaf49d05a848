"""Per-step inference time of the ``drl`` local planner (observation -> command), one thread.

Times ``DRLPlanner.compute`` (downsampling, subgoal polar coordinates, one GRU step of the
policy, action scaling) on recorded-like observations from a training world, against the bare
network forward of the same step in the same run. Medians and p99 over ``--steps`` calls.
Last line: ``RESULT drl_inference_ms=<median> ms``.

    .venv/bin/python bench/drl_inference.py [--steps 2000] [--model PATH]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from arena_planners.base import make_planner
from arena_planners.training.curriculum import Stage
from arena_planners.training.env import ArenaVectorEnv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--model", default="", help="model file (default: the shipped model)")
    args = ap.parse_args()
    planner = make_planner("drl", overrides={"model_path": args.model} if args.model else None)
    env = ArenaVectorEnv(1, stage=Stage(0, 10, 0.2, 3, 5))
    env.reset(seed=0)
    sim = env.core.sim
    observations = []
    rng = np.random.default_rng(0)
    for _ in range(200):
        observations.append(sim.observation(0).replace(subgoal=env.core.subgoal[0].copy(), local_plan=np.zeros((2, 2))))
        env.step(rng.uniform(-1, 1, size=(1, 2)))
    times = []
    for k in range(args.steps):
        obs = observations[k % len(observations)]
        t0 = time.perf_counter()
        planner.compute(obs)
        times.append((time.perf_counter() - t0) * 1e3)
    net, h = planner.net, planner.net.initial_state(1)
    x = torch.zeros(1, net.config.obs_size)
    start = torch.zeros(1, dtype=torch.bool)
    bare = []
    with torch.inference_mode():
        for _ in range(args.steps):
            t0 = time.perf_counter()
            net.step(x, h, start)
            bare.append((time.perf_counter() - t0) * 1e3)
    p99 = float(np.percentile(times, 99))
    print(f"model {planner.model_path} (scan {net.config.scan_size}, fc {net.config.fc_size}, "
          f"GRU {net.config.memory_size}), torch threads {torch.get_num_threads()}")
    print(f"planner.compute: median {statistics.median(times):.3f} ms, p99 {p99:.3f} ms over {args.steps} steps")
    print(f"network step alone: median {statistics.median(bare):.3f} ms "
          f"(compute / network = {statistics.median(times) / statistics.median(bare):.2f})")
    print(f"RESULT drl_inference_ms={statistics.median(times):.3f} ms")


if __name__ == "__main__":
    main()
