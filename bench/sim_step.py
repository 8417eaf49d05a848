"""Simulator step speed: one world and 64 worlds batched (office map, 20 obstacles, 360 beams).

Each figure is also given as a ratio against a naive simulator step in the same process:
the same robot and obstacle motion in plain Python with a per-beam Python ray-marcher
(fixed 0.5-cell steps on the occupancy grid, then a ray-circle test per obstacle).
Only step() calls are timed; episodes that end are reset outside the timed region.

    python bench/sim_step.py [--steps 2000] [--repeats 5]

Last two lines: ``RESULT sim_single_steps_per_s=<n> steps/s`` and
``RESULT sim_batched64_world_steps_per_s=<n> steps/s``.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

from arena_sim.scenario import resolve_scenario
from arena_sim.simulation import BatchedSimulation, SimParams, Simulation
from arena_sim.types import RobotParams


def policy(k: int, n: int = 1) -> np.ndarray:
    """Drive forward while weaving, so the robot meets walls and obstacles."""
    w = 1.5 * np.sin(0.05 * k + np.arange(n))
    return np.stack([np.full(n, 0.3), w], axis=1)


def naive_scan(occ, origin, res, pose, obstacles, beams, range_max):
    """Per-beam Python ray-marcher: 0.5-cell steps on the grid, then ray-circle tests."""
    h, w = len(occ), len(occ[0])
    out = []
    step = 0.5 * res
    for i in range(beams):
        a = pose[2] - math.pi + i * 2.0 * math.pi / beams
        dx, dy = math.cos(a), math.sin(a)
        t = 0.0
        hit = math.inf
        while t <= range_max:
            ix = int((pose[0] + t * dx - origin[0]) / res)
            iy = int((pose[1] + t * dy - origin[1]) / res)
            if ix < 0 or iy < 0 or ix >= w or iy >= h or occ[iy][ix]:
                hit = t
                break
            t += step
        for ox, oy, _, _, r in obstacles:
            fx, fy = pose[0] - ox, pose[1] - oy
            b = fx * dx + fy * dy
            disc = b * b - (fx * fx + fy * fy - r * r)
            if disc >= 0.0:
                t0 = -b - math.sqrt(disc)
                if 0.0 <= t0 < hit:
                    hit = t0
        out.append(hit if hit <= range_max else math.inf)
    return np.asarray(out, dtype=np.float32)


def naive_steps_per_s(world, obstacles, robot, n_steps):
    occ = world.occupied.tolist()
    pose = [6.0, 12.5, 0.0]
    obs = [list(o) for o in obstacles]
    t0 = time.perf_counter()
    for k in range(n_steps):
        v, w = (float(c) for c in policy(k)[0])
        dt = robot.control_dt
        pose = [pose[0] + v * dt * math.cos(pose[2]), pose[1] + v * dt * math.sin(pose[2]), pose[2] + w * dt]
        for o in obs:
            o[0] += o[2] * dt
            o[1] += o[3] * dt
        naive_scan(occ, world.origin, world.resolution, pose, obs, robot.lidar_beams, robot.lidar_range_max)
    return n_steps / (time.perf_counter() - t0)


def single_steps_per_s(sim, n_steps, seed):
    """(steps per wall second, CPU seconds per step)."""
    sim.reset(seed)
    elapsed, cpu, k = 0.0, 0.0, 0
    while k < n_steps:
        v, w = (float(c) for c in policy(k)[0])
        t0, c0 = time.perf_counter(), time.process_time()
        sim.step(v, w)
        elapsed += time.perf_counter() - t0
        cpu += time.process_time() - c0
        k += 1
        if sim.done:
            sim.reset(seed + k)
    return n_steps / elapsed, cpu / n_steps


def batched_world_steps_per_s(bsim, n_steps, seed):
    n = bsim.n
    """(world-steps per wall second, CPU seconds per world-step)."""
    for i in range(n):
        bsim.reset_world(i, seed + i)
    elapsed, cpu = 0.0, 0.0
    for k in range(n_steps):
        cmd = policy(k, n)
        t0, c0 = time.perf_counter(), time.process_time()
        out = bsim.step(cmd)
        elapsed += time.perf_counter() - t0
        cpu += time.process_time() - c0
        for i in np.flatnonzero(out.terminated | out.truncated):
            bsim.reset_world(int(i), seed + 1000 * k + int(i))
    return n * n_steps / elapsed, cpu / (n * n_steps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="single-world steps per repeat")
    ap.add_argument("--batched-steps", type=int, default=200, help="batched steps (of 64 worlds) per repeat")
    ap.add_argument("--naive-steps", type=int, default=10, help="naive baseline steps per repeat")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    robot, params = RobotParams.load(), SimParams.load()
    world, scenario = resolve_scenario("office", obstacles=20, robot=robot)
    assert scenario.n_obstacles == 20 and robot.lidar_beams == 360
    sim = Simulation(world, scenario, robot, params)
    bsim = BatchedSimulation(robot, params, 64, world, scenario)
    single_steps_per_s(sim, 50, 0)  # compile / load the numba cache
    batched_world_steps_per_s(bsim, 5, 0)
    obs, _ = sim.reset(0)

    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at start; "
          f"{bsim.threads} threads for the batch", flush=True)
    naive, single, batched, cpu1, cpu64 = [], [], [], [], []
    for r in range(args.repeats):
        naive.append(naive_steps_per_s(world, obs.obstacles, robot, args.naive_steps))
        rate, cpu = single_steps_per_s(sim, args.steps, 100 * r)
        single.append(rate)
        cpu1.append(cpu)
        rate, cpu = batched_world_steps_per_s(bsim, args.batched_steps, 100 * r)
        batched.append(rate)
        cpu64.append(cpu)
        print(f"repeat {r}: naive {naive[-1]:.1f} steps/s, single {single[-1]:.0f} steps/s, "
              f"batched64 {batched[-1]:.0f} world-steps/s", flush=True)
    nv, sg, bt = (statistics.median(x) for x in (naive, single, batched))
    print(f"naive Python ray-marcher: {nv:.1f} steps/s (median of {args.repeats})")
    print(f"single world: {sg:.0f} steps/s = {sg / nv:.0f}x naive (target >= 5000); "
          f"CPU {statistics.median(cpu1) * 1e6:.0f} us/step")
    print(f"batched 64 worlds: {bt:.0f} world-steps/s = {bt / nv:.0f}x naive (target >= 30000); "
          f"CPU {statistics.median(cpu64) * 1e6:.0f} us/world-step")
    print(f"load average {os.getloadavg()[0]:.1f} at the end (other processes share the cores)")
    print(f"RESULT sim_single_steps_per_s={sg:.0f} steps/s")
    print(f"RESULT sim_batched64_world_steps_per_s={bt:.0f} steps/s")


if __name__ == "__main__":
    main()
