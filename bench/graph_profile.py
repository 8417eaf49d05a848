"""Where the lockstep graph's time goes: each node's main-thread CPU per step, by kind of work.

    .venv/bin/python bench/graph_profile.py [--seconds 30] [--map office] [--obstacles 10] [--speed 0.2]

Runs ``python -m arena_sim.bringup --planner dwa`` with ``ARENA_PROFILE_DIR`` set, so every node
runs under cProfile timed by its main thread's CPU (arena_sim.node_start), stops it after
``--seconds``, and splits the CPU each node spent inside its executor loop (``spin_once``, where
every callback runs) into:
- executor: rclpy's C++ EventsExecutor (the global planner's SingleThreadedExecutor, in Python):
  waiting is not CPU, so this is taking messages (rmw, deserialization into bytes or message
  objects) and dispatching callbacks;
- DDS writes: the publish calls (serialization and Fast DDS's synchronous write to each reader);
- messages: building and reading messages in Python (arena_sim.cdr, arena_sim.codec, rosidl
  message classes);
- rclpy Python: rclpy's own Python code (publisher wrapper, the /clock time source, context);
- core: the node's computation (the planner, the waypoint generator, the simulation step, A*,
  the evaluator's metrics);
- other: the rest: the node's own callbacks and lockstep bookkeeping, and the standard library
  under them (for the global planner mostly its Python executor's, e.g. contextlib).
Per step = divided by the simulation steps in the profile. cProfile's own cost inflates the
Python parts (about 1.5-2x here); ``bench/lockstep_graph.py`` gives the unprofiled CPU per node.
Last line: ``RESULT graph_profile_steps=<n> steps``.
"""
from __future__ import annotations

import argparse
import os
import pstats
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NODES = {"simulator": "arena_sim.node", "waypoint_generator": "arena_waypoint.node",
         "local_planner": "arena_planners.node", "global_planner": "arena_planners.global_planner_node",
         "evaluator": "arena_eval.node"}
CORE = (("arena_planners/dwa.py", "compute"), ("arena_waypoint/waypoint.py", "needs_plan"),
        ("arena_waypoint/waypoint.py", "update"), ("arena_waypoint/waypoint.py", "set_plan"),
        ("arena_sim/simulation.py", "step"), ("arena_planners/astar.py", "plan"),
        ("arena_eval/metrics.py", "feed"))
KINDS = ("executor", "DDS writes", "messages", "rclpy Python", "core", "other")


EXECUTOR_FILES = ("rclpy/executors.py", "rclpy/task.py", "rclpy/callback_groups.py", "rclpy/waitable.py")


def split(stats: pstats.Stats) -> dict[str, float]:
    """Seconds of each kind inside the executor loop."""
    out = dict.fromkeys(KINDS, 0.0)
    loop = 0.0
    for (path, _line, name), (_cc, _nc, tt, ct, _callers) in stats.stats.items():
        pybind = "rclpy._rclpy_pybind11" in name
        if (pybind and name.endswith(".spin_once>")) or (path.endswith("rclpy/executors.py") and name == "spin_once"):
            loop += ct
        if pybind and ".publish" in name:
            out["DDS writes"] += tt
        elif pybind or path.endswith(EXECUTOR_FILES):
            out["executor"] += tt
        elif path.endswith(("arena_sim/cdr.py", "arena_sim/codec.py")) or "_msgs/msg/" in path \
                or "builtin_interfaces/msg/" in path:
            out["messages"] += tt
        elif "/rclpy/" in path:
            out["rclpy Python"] += tt
        if any(path.endswith(f) and name == n for f, n in CORE):
            out["core"] += ct
    out["other"] = max(0.0, loop - sum(v for k, v in out.items() if k != "other"))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="wall seconds the graph runs (default 30)")
    ap.add_argument("--map", default="office")
    ap.add_argument("--obstacles", type=int, default=10)
    ap.add_argument("--speed", type=float, default=0.2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="arena_graph_profile_") as tmp:
        prof = Path(tmp) / "prof"
        env = dict(os.environ, ARENA_PROFILE_DIR=str(prof), ROS_LOG_DIR=str(Path(tmp) / "log"))
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        cmd = [sys.executable, "-m", "arena_sim.bringup", "--map", args.map, "--planner", "dwa",
               "--obstacles", str(args.obstacles), "--speed", str(args.speed), "--episodes", "1000", "--seed", "1",
               "--out", str(Path(tmp) / "out"), "--domain-id", str(random.SystemRandom().randrange(120, 230))]
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(args.seconds)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        missing = [n for n, m in NODES.items() if not (prof / f"{m}.prof").is_file()]
        if missing:
            raise SystemExit(f"no profile from {', '.join(missing)}:\n{err[-2000:]}")
        stats = {n: pstats.Stats(str(prof / f"{m}.prof")) for n, m in NODES.items()}
    steps = sum(v[1] for (path, _l, name), v in stats["simulator"].stats.items()
                if path.endswith("arena_sim/simulation.py") and name == "step")
    print(f"main-thread CPU ms per step inside the executor loop (cProfile; {steps} steps in {args.seconds:g} s, "
          f"map {args.map}, {args.obstacles} obstacles at {args.speed} m/s)")
    print("| node | " + " | ".join(KINDS) + " | total |")
    print("|---|" + "---:|" * (len(KINDS) + 1))
    for n, s in stats.items():
        parts = split(s)
        print(f"| {n} | " + " | ".join(f"{1e3 * parts[k] / max(steps, 1):.2f}" for k in KINDS)
              + f" | {1e3 * sum(parts.values()) / max(steps, 1):.2f} |")
    print(f"RESULT graph_profile_steps={steps} steps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
