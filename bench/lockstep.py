"""Lockstep speed of the simulator node alone, through DDS (target: >= 500 steps/s).

    .venv/bin/python bench/lockstep.py [--steps-per-episode 200] [--episodes 10] [--repeats 3]

Starts ``python -m arena_sim.node`` (lockstep, office map, 20 obstacles, 360 beams) and a
trivial command node in a separate process that answers every /odom(t_k) with a
/cmd_vel stamped t_k. Each step is one full round trip: /odom, /scan, /clock, /obstacles
out, /cmd_vel back, one core step. The command node times the steps from the first
observation to ``suite_end``, so node start-up is not counted. As the baseline, the same
core steps in this process without DDS (``Simulation.step``), for the ratio.
Last line: ``RESULT lockstep_sim_only_steps_per_s=<median> steps/s``.
"""
from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def commander() -> int:
    """The trivial command node: answer /odom(t_k) with /cmd_vel(t_k); report the step rate."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from arena_sim import codec
    from arena_sim.node_toolkit import make_executor

    rclpy.init()
    node = rclpy.create_node("commander")
    cmd_pub = node.create_publisher(codec.TOPICS["/cmd_vel"].msg_type, "/cmd_vel", codec.qos_for("/cmd_vel"))
    times: list[float] = []
    done = []
    pending: dict[int, int] = {}  # stamp -> parts of t_k seen (odom, scan)

    def on_part(msg):
        # Like a planner: answer t_k once both /odom(t_k) and /scan(t_k) are in.
        stamp = codec.time_to_stamp(msg.header.stamp)
        if pending.get(stamp, 0) == 0:
            pending.clear()
            pending[stamp] = 1
            return
        del pending[stamp]
        times.append(time.perf_counter())
        # A gentle turn keeps the robot away from walls for the episode's length.
        cmd_pub.publish(codec.encode_command(0.05, 0.3, stamp))

    def on_event(msg):
        if codec.decode_event(msg)["type"] == "suite_end":
            done.append(time.perf_counter())

    for topic in ("/odom", "/scan"):
        node.create_subscription(codec.TOPICS[topic].msg_type, topic, on_part, codec.qos_for(topic))
    node.create_subscription(codec.TOPICS["/arena/events"].msg_type, "/arena/events", on_event,
                             codec.qos_for("/arena/events"))
    ex = make_executor(os.environ.get("ARENA_BENCH_EXECUTOR", "events"))
    ex.add_node(node)
    try:
        while not done:
            ex.spin_once(timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 1
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    # Observations = steps + one first observation per episode; the step count comes from the sim.
    print(f"OBSERVATIONS {len(times)} WALL {done[0] - times[0]:.6f}", flush=True)
    return 0


def core_rate(steps: int, obstacles: int) -> float:
    """Steps/s of the core alone (same scenario, no DDS, no codec)."""
    from arena_sim.scenario import resolve_scenario
    from arena_sim.simulation import SimParams, Simulation
    from arena_sim.types import RobotParams

    robot = RobotParams.load()
    world, sc = resolve_scenario("office", None, obstacles, 0.2, robot)
    sim = Simulation(world, sc, robot, SimParams.load())
    sim.reset(1)
    sim.step(0.05, 0.3)
    t0 = time.perf_counter()
    n = 0
    while n < steps:
        if sim.done:
            sim.reset(n)
        sim.step(0.05, 0.3)
        n += 1
    return n / (time.perf_counter() - t0)


def one_run(args, domain_id: int, log_dir: str) -> tuple[float, int]:
    # The environment bringup gives its nodes (synchronous Fast DDS publication included).
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=log_dir)
    env.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    timeout_s = args.steps_per_episode * 0.1
    sim_cmd = [sys.executable, "-m", "arena_sim.node", "--ros-args",
               "--params-file", str(ROOT / "params/simulator.yaml"),
               "--params-file", str(ROOT / "params/simulator_node.yaml"),
               "-p", f"episodes:={args.episodes}", "-p", f"obstacles:={args.obstacles}", "-p", "map:=office",
               "-p", f"timeout_s:={timeout_s}", "-p", "lockstep_stall_s:=30.0"]
    cmd = subprocess.Popen([sys.executable, __file__, "--commander"], env=env, cwd=ROOT,
                           stdout=subprocess.PIPE, text=True, start_new_session=True)
    sim = subprocess.Popen(sim_cmd, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                           text=True, start_new_session=True)
    try:
        _, sim_err = sim.communicate(timeout=600)
        out, _ = cmd.communicate(timeout=60)
    finally:
        for p in (sim, cmd):
            if p.poll() is None:
                p.kill()
                p.wait()
    if sim.returncode != 0 or cmd.returncode != 0:
        raise SystemExit(f"run failed: simulator exit {sim.returncode}, commander exit {cmd.returncode}\n{sim_err}")
    line = [ln for ln in out.splitlines() if ln.startswith("OBSERVATIONS")][-1].split()
    observations, wall = int(line[1]), float(line[3])
    steps = observations - args.episodes  # each episode's first observation is not a step
    return steps / wall, steps


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--commander", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--steps-per-episode", type=int, default=200, help="episode time limit in steps")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--obstacles", type=int, default=20)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    if args.commander:
        return commander()
    base = core_rate(2000, args.obstacles)
    print(f"baseline: core alone (no DDS) {base:,.0f} steps/s")
    rates = []
    with tempfile.TemporaryDirectory(prefix="arena_bench_lockstep_") as log_dir:
        for r in range(args.repeats):
            rate, steps = one_run(args, random.Random(time.time_ns()).randrange(100, 230), log_dir)
            rates.append(rate)
            print(f"run {r + 1}: {steps} lockstep steps at {rate:,.0f} steps/s "
                  f"({rate / base:.3f} of the core alone, {rate * 0.1:.0f}x real time)", flush=True)
    med = statistics.median(rates)
    print(f"median {med:,.0f} steps/s over {args.repeats} runs = {med / base:.3f} x the core alone; "
          f"target >= 500 steps/s")
    print(f"RESULT lockstep_sim_only_steps_per_s={med:.0f} steps/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
