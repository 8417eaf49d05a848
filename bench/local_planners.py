"""Per-call compute time of every available local planner on the same recorded observations.

Observations are recorded once: DWA drives episodes through the headless pipeline
(arena_sim Simulation on the office map with 10 moving obstacles, A* global planner, spatial-
horizon waypoint generator: arena_eval.episode.run_episode), and every observation a local
planner got is kept (with ground-truth obstacles, for planners that need them). Each planner
then computes a command for every recorded observation, in order (so warm starts see
consecutive steps), twice: the first pass warms up (MPC/TEB build their CasADi functions,
TEB one per band size; its p95 is reported as "cold"), the second is timed. Figures are the
median of ``--repeats`` timed passes of each statistic; the ratio column is against DWA,
timed in the same process; "cpu med" is the median CPU time per call (less sensitive to other
processes on a shared machine). drl and cadrl are included when they can be built.

    python bench/local_planners.py [--episodes 2] [--episode-s 40] [--repeats 3] [--obstacles 10]
                                   [--planners dwa,cadrl] [--variant 'mpc:tol=1e-4,mu_init=0.1' ...]

``--variant PLANNER:KEY=VALUE,...`` adds a row for the planner with those parameter overrides
(e.g. the previous settings), timed in the same process as the shipped ones.

Last lines: one ``RESULT <planner>_median_ms=<n> ms`` per planner.
"""
from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from arena_eval.episode import run_episode
from arena_planners.astar import AStarParams, AStarPlanner
from arena_planners.base import available, make_planner
from arena_sim.errors import ArenaError
from arena_sim.params import parse_param_overrides
from arena_sim.scenario import resolve_scenario
from arena_sim.simulation import SimParams, Simulation
from arena_sim.types import RobotParams
from arena_waypoint.waypoint import WaypointGenerator, WaypointParams


class Recorder:
    """DWA as the driver; declares it needs obstacles so the observations carry them."""

    needs_obstacles = True

    def __init__(self, robot):
        self.driver = make_planner("dwa", robot)
        self.observations = []

    def reset(self):
        self.driver.reset()

    def compute(self, obs):
        self.observations.append(obs)
        return self.driver.compute(obs)


def record(robot, episodes: int, episode_s: float, obstacles: int, seed: int):
    world, scenario = resolve_scenario("office", obstacles=obstacles, speed=0.2, robot=robot)
    sim = Simulation(world, scenario, robot, SimParams.load(overrides={"timeout_s": episode_s}))
    recorder = Recorder(robot)
    for e in range(episodes):
        run_episode(sim, WaypointGenerator(WaypointParams.load()), AStarPlanner(robot, AStarParams.load()),
                    recorder, np.random.SeedSequence([seed, 0, e]), e, wire="none")
    return recorder.observations


def one_pass(planner, observations) -> tuple[np.ndarray, np.ndarray]:
    """Wall-clock and CPU time [ms] of each compute() call (CPU time is what the load of a
    shared machine changes least)."""
    planner.reset()
    wall, cpu = np.empty(len(observations)), np.empty(len(observations))
    for i, obs in enumerate(observations):
        t0, c0 = time.perf_counter(), time.process_time()
        planner.compute(obs)
        wall[i], cpu[i] = time.perf_counter() - t0, time.process_time() - c0
    return wall * 1e3, cpu * 1e3


def parse_variant(text: str) -> tuple[str, str, dict]:
    """'mpc:tol=1e-4,mu_init=0.1' -> ('mpc[tol=1e-4,mu_init=0.1]', 'mpc', {'tol': 0.0001, 'mu_init': 0.1})."""
    name, _, body = text.partition(":")
    try:
        overrides = dict(parse_param_overrides([i for i in body.split(",") if i], "--variant"))
    except ArenaError as e:
        raise SystemExit(str(e)) from None
    return f"{name}[{body}]", name, overrides


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--episode-s", type=float, default=40.0, help="sim seconds per recorded episode")
    ap.add_argument("--obstacles", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--variant", action="append", default=[], metavar="PLANNER:KEY=VALUE,...",
                    help="extra row: a planner with parameter overrides (repeatable)")
    ap.add_argument("--planners", default="dwa,mpc,teb,drl,cadrl",
                    help="comma-separated planners to time (dwa, the ratio's baseline, always runs)")
    args = ap.parse_args()

    robot = RobotParams.load()
    observations = record(robot, args.episodes, args.episode_s, args.obstacles, args.seed)
    print(f"recorded {len(observations)} observations (office, {args.obstacles} obstacles, "
          f"{args.episodes} x {args.episode_s:.0f} s); load average {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} CPUs")

    variants = [parse_variant(v) for v in args.variant]
    rows = []  # each variant right after its planner, so both see about the same load
    wanted = ["dwa"] + [p for p in args.planners.split(",") if p and p != "dwa"]
    for name in wanted:
        if name in available():
            rows += [(name, name, {})] + [v for v in variants if v[1] == name]
    rows += [v for v in variants if v[1] not in available()]  # make_planner names the unknown one
    results = {}
    for label, name, overrides in rows:
        try:
            planner = make_planner(name, robot, overrides=overrides or None)
        except (ArenaError, ImportError, OSError) as e:
            print(f"{label}: skipped ({e})")
            continue
        cold, _ = one_pass(planner, observations)
        med, p95, cpu_med = [], [], []
        for _ in range(args.repeats):
            t, c = one_pass(planner, observations)
            med.append(np.median(t))
            p95.append(np.percentile(t, 95))
            cpu_med.append(np.median(c))
        results[label] = (statistics.median(med), statistics.median(p95), statistics.median(cpu_med),
                         float(np.percentile(cold, 95)), float(cold.max()), planner.failures)

    base = results["dwa"][0]
    width = max(8, *(len(k) for k in results))
    print(f"{'planner':{width}s} {'median ms':>10s} {'p95 ms':>8s} {'cpu med':>8s} {'x dwa':>6s} {'cold p95':>9s} "
          f"{'cold max':>9s} {'failures':>8s}")
    for name, (med, p95, cpu, cold95, cold_max, fails) in results.items():
        print(f"{name:{width}s} {med:10.2f} {p95:8.2f} {cpu:8.2f} {med / base:6.2f} {cold95:9.2f} {cold_max:9.1f} "
              f"{fails:8d}")
    for name, (med, *_rest) in results.items():
        print(f"RESULT {name}_median_ms={med:.2f} ms")


if __name__ == "__main__":
    main()
