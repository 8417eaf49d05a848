"""Lockstep speed of the whole navigation graph through DDS (target: >= 100 steps/s).

    .venv/bin/python bench/lockstep_graph.py [--map office] [--obstacles 10] [--speed 0.2] \
        [--steps 1000] [--warmup 50] [--repeats 3]

Each repeat starts ``python -m arena_sim.bringup --planner dwa`` (simulator, A* global
planner, waypoint generator, DWA local planner and evaluator, each its own process) in a
fresh ROS domain. An observer node in this process counts /clock messages (the simulator
publishes one per observation) and times ``--steps`` of them with the wall clock, starting
after the ``--warmup``-th, so node start-up and the first plans are not counted; then it
stops the graph with Ctrl-C. It also reads each node's CPU time from /proc over the same
window (CPU ms per step and node: where the time goes). Every step is a full lockstep round
trip: /odom, /scan, /clock out; /subgoal, /local_plan (and a GetPlan when the waypoint
replans); /cmd_vel back.
Baseline, in this process: the same cell's episodes headless (``arena_eval.cell.CellRunner``,
codec round trips on, no DDS), for the ratio graph / headless.
Last line: ``RESULT lockstep_graph_dwa_steps_per_s=<median> steps/s``.

``--record``: each repeat runs the graph twice, plain and with ``--record`` (the recorder node
writing every contract topic to an MCAP bag), and reports the ratio recorded / plain of the
lockstep rate and the bag's size per minute of sim time.
"""
from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CLK_TCK = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process (0 if it is gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / CLK_TCK
    except (OSError, IndexError, ValueError):
        return 0.0


def _nodes_of(launcher_pid: int) -> dict[str, int]:
    """{node name: pid} of the launcher's children (named by their ``__node:=`` remap)."""
    out = {}
    try:
        with open(f"/proc/{launcher_pid}/task/{launcher_pid}/children") as f:
            pids = [int(p) for p in f.read().split()]
    except OSError:
        return out
    for pid in pids:
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                args = f.read().decode(errors="replace").split("\0")
        except OSError:
            continue
        name = next((a.split(":=", 1)[1] for a in args if a.startswith("__node:=")), str(pid))
        out[name] = pid
    return out


def _bag_size_per_sim_minute(out: Path) -> float:
    """MB per minute of sim time of the bag under ``out``/bags/ (sizes and duration from the bag)."""
    import yaml
    bags = [p for p in (out / "bags").glob("*") if p.is_dir()]
    if not bags:
        return float("nan")
    meta = yaml.safe_load((bags[0] / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    size = sum(f.stat().st_size for f in bags[0].glob("*.mcap"))
    return size / 1e6 / max(meta["duration"]["nanoseconds"] / 60e9, 1e-9)


def graph_run(args, domain_id: int, record: bool = False) -> tuple[float, dict[str, float], float]:
    """One lockstep run: (steps/s over the timed window, {node: CPU ms per step}, bag MB per
    sim minute or NaN)."""
    import rclpy
    from rclpy.context import Context

    from arena_sim.node_toolkit import make_executor, step_subscription

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("bench_observer", context=ctx)
    stamps: list[float] = []
    done = threading.Event()
    total = args.warmup + args.steps

    def on_clock(_msg):
        stamps.append(time.perf_counter())
        if len(stamps) == args.warmup:
            marks["cpu0"] = {n: _cpu_s(p) for n, p in _nodes_of(proc.pid).items()}
        if len(stamps) >= total and not done.is_set():
            marks["cpu1"] = {n: _cpu_s(p) for n, p in _nodes_of(proc.pid).items()}
            done.set()

    marks: dict = {}
    # The observer is a sixth process on the same cores: it takes /clock raw through the
    # EventsExecutor, the lightest reader (a SingleThreadedExecutor spends ~0.5 ms CPU per message).
    step_subscription(node, "/clock", on_clock, raw=True)
    executor = make_executor("events", context=ctx)
    executor.add_node(node)
    stop_spin = threading.Event()

    def spin_loop():
        while not stop_spin.is_set():
            executor.spin_once(timeout_sec=0.1)
    spin = threading.Thread(target=spin_loop, daemon=True)
    spin.start()
    with tempfile.TemporaryDirectory(prefix="arena_bench_graph_") as tmp:
        env = dict(os.environ, ROS_LOG_DIR=str(Path(tmp) / "ros_log"))
        cmd = [sys.executable, "-m", "arena_sim.bringup", "--map", args.map, "--planner", "dwa",
               "--obstacles", str(args.obstacles), "--speed", str(args.speed), "--episodes", "1000",
               "--seed", str(args.seed), "--out", str(Path(tmp) / "out"), "--domain-id", str(domain_id)]
        cmd += ["--record"] if record else []
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            finished = done.wait(timeout=args.timeout)
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                _, err = proc.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate()
            stop_spin.set()
            spin.join(timeout=5)
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
        size = _bag_size_per_sim_minute(Path(tmp) / "out") if record and finished else float("nan")
    if not finished:
        raise SystemExit(f"the graph made {len(stamps)} of {total} steps within {args.timeout} s:\n{err[-2000:]}")
    window = stamps[total - 1] - stamps[args.warmup - 1]
    cpu = {n: 1e3 * (marks["cpu1"].get(n, 0.0) - t0) / args.steps for n, t0 in marks["cpu0"].items()}
    return args.steps / window, cpu, size


def headless_rate(args) -> float:
    """Steps/s of the same cell run by the cores in this process (codec round trips included)."""
    from arena_eval.cell import CellRunner, CellSpec

    runner = CellRunner(CellSpec(planner="dwa", map=args.map, obstacles=args.obstacles, speed=args.speed,
                                 seed=args.seed))
    from arena_sim.types import RobotParams
    dt = RobotParams.load().control_dt
    runner.run(0)  # warm-up: compiled kernels, caches
    steps, t0 = 0, time.perf_counter()
    k = 1
    while steps < args.steps:
        rec = runner.run(k)
        steps += int(round(rec.time_s / dt))
        k += 1
    return steps / (time.perf_counter() - t0)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--map", default="office")
    p.add_argument("--obstacles", type=int, default=10)
    p.add_argument("--speed", type=float, default=0.2)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--steps", type=int, default=1000, help="timed steps per repeat")
    p.add_argument("--warmup", type=int, default=50, help="steps before the timing starts")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--timeout", type=float, default=300.0, help="wall seconds a repeat may take")
    p.add_argument("--record", action="store_true", help="also run each repeat with --record: the recording's cost")
    args = p.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    import random
    rates, cpus, ratios, sizes = [], [], [], []
    for r in range(args.repeats):
        domain_id = random.SystemRandom().randrange(120, 230)
        rate, cpu, _ = graph_run(args, domain_id)
        rates.append(rate)
        cpus.append(cpu)
        print(f"repeat {r + 1}/{args.repeats}: {rate:.1f} steps/s (load average {os.getloadavg()[0]:.2f})", flush=True)
        if args.record:
            rec_rate, _, size = graph_run(args, random.SystemRandom().randrange(120, 230), record=True)
            ratios.append(rec_rate / rate)
            sizes.append(size)
            print(f"  recorded: {rec_rate:.1f} steps/s, recorded / plain = {rec_rate / rate:.3f}, "
                  f"bag {size:.2f} MB per sim minute", flush=True)
    if args.record:
        print(f"recording: rate recorded / plain = {statistics.median(ratios):.3f} (median of {len(ratios)}), "
              f"bag {statistics.median(sizes):.2f} MB per minute of sim time")
    names = sorted({n for c in cpus for n in c})
    print("CPU ms per step (median over repeats): " + ", ".join(
        f"{n} {statistics.median(c.get(n, 0.0) for c in cpus):.2f}" for n in names), flush=True)
    base = headless_rate(args)
    med = statistics.median(rates)
    print(f"headless (same cores, one process, no DDS): {base:.1f} steps/s; graph / headless = {med / base:.3f}")
    print(f"map {args.map}, {args.obstacles} obstacles at {args.speed} m/s, {args.steps} steps x {args.repeats}, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    print(f"RESULT lockstep_graph_dwa_steps_per_s={med:.1f} steps/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
