"""What the paper's grid costs: ms per control step per planner, split by part, and the hours.

    .venv/bin/python bench/grid_cost.py [--planners dwa,mpc,teb,drl] [--episodes 2] [--seed 9]

Runs a fixed sample of headless episodes per planner (``arena_eval.cell.CellRunner``, round
trips on, as the suites run them: ``--wire values``; ``bytes`` is what ``arena_eval.run`` does):
both maps, a low cell (5 obstacles, 0.1 m/s) and a high one (20 obstacles, 0.3 m/s). Every part
of the loop is timed by wrapping its call: the local planner's compute, the simulator's step,
the waypoint generator (needs_plan + update), A*; the rest (round trips, events, metrics, the
loop) is the episode's wall time minus those. Prints, per planner, ms per control step by part
and seconds per episode, then projects the wall hours of the paper's grid (2 maps x 9 cells x
100 episodes per planner) at ``--jobs 2`` from the mean episode time of the sample (the sample's
cells stand for the grid's; the real chunks' times are in README). ``--baseline-wire messages``
also runs each planner's sample with the round trips through rclpy's message objects (the loop
before arena_sim.cdr) in the same process, for the ratio of the loop overheads. Last lines:
``RESULT loop_overhead_ms=<n> ms`` (everything but the planner, mean over planners) and
``RESULT grid_hours=<n> h`` (all planners sampled).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from arena_eval.cell import CellRunner, CellSpec  # noqa: E402

CELLS = [("office", 5, 0.1), ("office", 20, 0.3), ("empty", 5, 0.1), ("empty", 20, 0.3)]
GRID_EPISODES_PER_PLANNER = 2 * 9 * 100
JOBS = 2


class Timed:
    """Wraps ``obj.name`` so that every call adds its wall time to ``totals[part]``."""

    def __init__(self, totals: dict, part: str, obj, name: str):
        fn = getattr(obj, name)

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                totals[part] += time.perf_counter() - t0
                if part == "planner":
                    totals["steps"] += 1
        setattr(obj, name, timed)


def measure(planner: str, episodes: int, seed: int, wire: str = "values") -> dict:
    totals: dict = defaultdict(float)
    episode_s = []
    for cell_index, (map_, n, v) in enumerate(CELLS):
        runner = CellRunner(CellSpec(planner=planner, map=map_, obstacles=n, speed=v, seed=seed,
                                     cell_index=cell_index, wire=wire))
        runner.run(0)  # warm-up: compilation and first-call costs are not the grid's
        Timed(totals, "planner", runner.local_planner, "compute")
        Timed(totals, "simulator", runner.sim, "step")
        Timed(totals, "waypoint", runner.waypoint, "needs_plan")
        Timed(totals, "waypoint", runner.waypoint, "update")
        Timed(totals, "astar", runner.global_planner, "plan")
        for k in range(1, episodes + 1):
            t0 = time.perf_counter()
            runner.run(k)
            dt = time.perf_counter() - t0
            totals["wall"] += dt
            episode_s.append(dt)
    steps = max(1.0, totals["steps"])
    parts = {p: 1e3 * totals[p] / steps for p in ("planner", "simulator", "waypoint", "astar")}
    parts["rest"] = 1e3 * totals["wall"] / steps - sum(parts.values())
    return {"ms": parts, "total_ms": 1e3 * totals["wall"] / steps, "episode_s": statistics.mean(episode_s),
            "steps_per_episode": steps / len(episode_s)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--planners", default="dwa,mpc,teb,drl")
    ap.add_argument("--episodes", type=int, default=2, help="timed episodes per sample cell (default 2)")
    ap.add_argument("--seed", type=int, default=9, help="suite seed of the sample (default 9)")
    ap.add_argument("--wire", default="values", choices=("values", "bytes", "messages"),
                    help="the loop's round trips (default values, as arena_eval.suite runs)")
    ap.add_argument("--baseline-wire", choices=("values", "bytes", "messages"),
                    help="also run every planner's sample with these round trips, in turn in this process, "
                         "and print the ratio of the loop overheads")
    args = ap.parse_args()
    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    print("| planner | planner ms/step | simulator | waypoint | A* | rest (round trips, events, loop) | total ms/step "
          "| steps/episode | s/episode | grid hours at --jobs 2 |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    hours, overhead, baseline = 0.0, [], []
    for planner in planners:
        m = measure(planner, args.episodes, args.seed, args.wire)
        h = m["episode_s"] * GRID_EPISODES_PER_PLANNER / JOBS / 3600.0
        hours += h
        ms = m["ms"]
        overhead.append(m["total_ms"] - ms["planner"])
        if args.baseline_wire:
            b = measure(planner, args.episodes, args.seed, args.baseline_wire)
            base = b["total_ms"] - b["ms"]["planner"]
            baseline.append(base)
            print(f"{planner}: loop overhead {overhead[-1]:.3f} ms ({args.wire}) against {base:.3f} ms "
                  f"({args.baseline_wire}, same process): {overhead[-1] / base:.2f}x", flush=True)
        print(f"| {planner} | {ms['planner']:.2f} | {ms['simulator']:.2f} | {ms['waypoint']:.2f} | {ms['astar']:.2f} "
              f"| {ms['rest']:.2f} | {m['total_ms']:.2f} | {m['steps_per_episode']:.0f} | {m['episode_s']:.1f} "
              f"| {h:.2f} |", flush=True)
    print(f"projected grid ({', '.join(planners)}; {GRID_EPISODES_PER_PLANNER} episodes each, --jobs {JOBS}): "
          f"{hours:.1f} h")
    if baseline:
        print(f"loop overhead {args.wire} / {args.baseline_wire} (mean over planners, same process): "
              f"{statistics.mean(overhead) / statistics.mean(baseline):.2f}")
    print(f"RESULT loop_overhead_ms={statistics.mean(overhead):.2f} ms")
    print(f"RESULT grid_hours={hours:.1f} h")
    return 0


if __name__ == "__main__":
    sys.exit(main())
