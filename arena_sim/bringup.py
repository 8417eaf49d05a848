"""``python -m arena_sim.bringup``: start the node graph as processes and run one suite.

    python -m arena_sim.bringup [--map office] [--planner dwa|none|NAME] [--obstacles 10]
        [--speed 0.2] [--scenario FILE] [--episodes 20] [--seed 1] [--cell-index 0]
        [--out DIR] [--resume] [--record [--record-topics T1,T2]] [--real-time-factor F]
        [--domain-id N] [--network]

Nodes (each ``python -m <module> --ros-args --params-file params/<file> -p ...`` in its own
session; those whose module is not installed are left out):
  simulator           arena_sim.node                     params/simulator.yaml + simulator_node.yaml
  global_planner      arena_planners.global_planner_node params/global_planner.yaml
  waypoint_generator  arena_waypoint.node                params/waypoint.yaml
  local_planner       arena_planners.node                params/<planner>.yaml (not with --planner none)
  evaluator           arena_eval.node                    params/evaluator.yaml, out_dir = --out
  recorder            arena_sim.recorder_node            params/recorder.yaml (only with --record), bag in OUT/bags/
The simulator waits for every started node (and for a /cmd_vel publisher), calls their
``~/reset`` services before each episode, and runs lockstep unless ``--real-time-factor``
is given. With ``--planner none`` your own node drives /cmd_vel: in lockstep it answers
each /odom with a TwistStamped whose header.stamp is that /odom's stamp; in real time it
publishes whenever it likes (a command older than cmd_timeout becomes a stop).

The graph stays on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; ``--network`` for
SUBNET) in domain ``--domain-id`` (default $ROS_DOMAIN_ID, else a free-looking random id,
printed). Output of each node goes to the terminal prefixed with its name and to
OUT/logs/<node>.log; rclpy's own logs go to OUT/logs (ROS_LOG_DIR).

Ctrl-C (or SIGTERM, SIGHUP) stops every node with SIGTERM, which each node handles as a
Ctrl-C (and which, unlike SIGINT, ends a node still in its interpreter's start-up without a
traceback), then SIGKILL for nodes that do not stop; a second Ctrl-C escalates at once.
Every node's parameters (its files and the ``-p`` values above) are read with the node's own
reader before any node starts. Exit codes: 0 suite finished and evaluated, 1 a node failed
(named), 2 bad options or parameters (one line, nothing started), 130 interrupted.
"""
from __future__ import annotations

import collections
import importlib.util
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from arena_eval.cli import Parser, add_episode_options, fail, record_topics
from arena_sim.errors import ArenaError, ConfigError, one_line
from arena_sim.node_start import LAUNCHER_PID_ENV
from arena_sim.params import PARAMS_DIR, parse_param_overrides
from arena_sim.scenario import default_cell

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
# Stop escalation: (signal, seconds to wait for the nodes to exit). SIGTERM, not SIGINT: in the
# first ~0.1 s of a node's interpreter, before any handler of ours, SIGINT prints a traceback.
STOP_STAGES = ((signal.SIGTERM, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 2.0))
EVALUATOR_FINISH_S = 60.0  # after suite_end, how long the evaluator may take to write summary.csv


@dataclass
class NodeSpec:
    name: str
    module: str
    params_files: list[Path]
    params: dict = field(default_factory=dict)


@dataclass
class Child:
    spec: NodeSpec
    proc: subprocess.Popen
    log_path: Path
    tail: collections.deque = field(default_factory=lambda: collections.deque(maxlen=40))
    pump: threading.Thread | None = None

    @property
    def name(self) -> str:
        return self.spec.name

    def last_error(self) -> str:
        """The node's last ``error:`` line, else its last output line."""
        lines = [ln.strip() for ln in self.tail if ln.strip()]
        errors = [ln for ln in lines if ln.startswith("error:") or "[ERROR]" in ln]
        return (errors or lines or ["(no output)"])[-1]


def build_parser() -> Parser:
    p = Parser(prog="python -m arena_sim.bringup", description=__doc__.split("\n")[0])
    add_episode_options(p, required=False, planner_help="local planner name (dwa, ...) or 'none' for your own node",
                        out_help="results directory (default results/ros_<map>_<planner>_<time>)")
    p.add_argument("--real-time-factor", type=float,
                   help="step on a wall-clock timer at this many times real time (default: lockstep)")
    p.add_argument("--domain-id", type=int, help="ROS domain id (default $ROS_DOMAIN_ID, else random)")
    p.add_argument("--network", action="store_true", help="let DDS discover beyond this host (SUBNET)")
    return p


def _module_exists(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def _ros_value(v) -> str:
    """A parameter value as rcl parses it (YAML): strings quoted, so 'office' or '123' stay strings."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_ros_value(x) for x in v) + "]"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(v)


def node_command(spec: NodeSpec) -> list[str]:
    # Through node_start: quiet on a signal during the node's imports, and gone with the launcher.
    cmd = [sys.executable, "-m", "arena_sim.node_start", spec.module, "--ros-args", "-r", f"__node:={spec.name}"]
    for f in spec.params_files:
        cmd += ["--params-file", str(f)]
    for k, v in spec.params.items():
        cmd += ["-p", f"{k}:={_ros_value(v)}"]
    return cmd


def check_options(args) -> None:
    """Validate the options; raise ArenaError with a one-line message."""
    for name, lo in (("episodes", 1), ("seed", 0), ("cell_index", 0), ("obstacles", 0)):
        v = getattr(args, name)
        if v is not None and v < lo:
            raise ConfigError(f"--{name.replace('_', '-')} = {v} must be >= {lo}")
    if args.speed is not None and not 0.0 <= args.speed <= 100.0:
        raise ConfigError(f"--speed = {args.speed} must be in [0, 100] m/s")
    if args.real_time_factor is not None and not 0.01 <= args.real_time_factor <= 1000.0:
        raise ConfigError(f"--real-time-factor = {args.real_time_factor} must be in [0.01, 1000]")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise ConfigError(f"--domain-id = {args.domain_id} must be in [0, 232]")
    if args.resume and args.out is None:
        raise ConfigError("--resume needs --out DIR (the run to continue)")
    record_topics(args, args.record)
    if args.planner != "none":
        from arena_planners.base import available, planner_class
        if args.planner not in available():
            raise ConfigError(f"--planner '{args.planner}' is not a registered local planner "
                              f"(available: {', '.join(available())}, none)")
        planner_class(args.planner)  # imports it: a missing module is an ArenaError here
        if not (PARAMS_DIR / f"{args.planner}.yaml").is_file():
            raise ConfigError(f"--planner '{args.planner}': parameter file {PARAMS_DIR / (args.planner + '.yaml')} "
                              "not found")
        from arena_planners.base import load_planner_params
        load_planner_params(args.planner, overrides=dict(parse_param_overrides(args.planner_param)))
    elif args.planner_param:
        raise ConfigError("--planner-param needs a --planner (with --planner none your own node has its own parameters)")
    if args.out is not None and (args.out / "episodes.csv").is_file() and not args.resume:
        from arena_eval.results import read_episodes
        if read_episodes(args.out / "episodes.csv"):
            raise ConfigError(f"{args.out / 'episodes.csv'} already holds results: pass --resume to continue "
                              "or choose another --out")


def finished_episodes(args, n_obstacles: int, speed: float) -> list[int]:
    """Indices (< --episodes) of the episodes --out's episodes.csv already holds for this run's
    cell, as the evaluator files them; empty without --resume or without the file."""
    path = args.out / "episodes.csv" if args.out is not None else None
    if not args.resume or path is None or not path.is_file():
        return []
    from arena_eval.results import CellKey, read_episodes, row_key

    key = CellKey(args.planner, str(args.map), int(n_obstacles), float(speed), int(args.seed))
    cell = (key.planner, key.map, key.obstacles, key.speed, key.seed)
    rows = read_episodes(path)  # a truncated last line (a crash) is not a finished episode
    return sorted({k[5] for k in map(row_key, rows) if k[:5] == cell and 0 <= k[5] < args.episodes})


def planner_params(args) -> dict:
    """--planner-param items as ROS parameters of the local-planner node."""
    return dict(parse_param_overrides(args.planner_param))


def plan_nodes(args, n_obstacles: int, speed: float) -> list[NodeSpec]:
    """The nodes to start, with their parameters; only those whose module is installed."""
    ros = {"use_sim_time": True}
    candidates = [
        NodeSpec("global_planner", "arena_planners.global_planner_node", [PARAMS_DIR / "global_planner.yaml"], ros),
        NodeSpec("waypoint_generator", "arena_waypoint.node", [PARAMS_DIR / "waypoint.yaml"], ros),
    ]
    if args.planner != "none":
        candidates.append(NodeSpec("local_planner", "arena_planners.node", [PARAMS_DIR / f"{args.planner}.yaml"],
                                   dict(ros, planner=args.planner, **planner_params(args))))
    candidates.append(NodeSpec("evaluator", "arena_eval.node", [PARAMS_DIR / "evaluator.yaml"],
                               dict(ros, out_dir=str(args.out), resume=bool(args.resume), planner=args.planner,
                                    map=str(args.map), obstacles=int(n_obstacles), speed=float(speed),
                                    seed=int(args.seed))))
    if args.record:
        from arena_eval.results import CellKey
        from arena_sim.bag import BAG_DIR, free_bag_path
        slug = CellKey(args.planner, str(args.map), int(n_obstacles), float(speed), int(args.seed)).slug
        candidates.append(NodeSpec("recorder", "arena_sim.recorder_node", [PARAMS_DIR / "recorder.yaml"],
                                   {"bag": str(free_bag_path(args.out / BAG_DIR, slug)),
                                    "topics": list(record_topics(args, True))}))
    others = [c for c in candidates if _module_exists(c.module)]
    sim = {"map": str(args.map), "scenario": str(args.scenario or ""), "episodes": args.episodes,
           "seed": args.seed, "cell_index": args.cell_index,
           "obstacles": -1 if args.obstacles is None else args.obstacles,
           "speed": -1.0 if args.speed is None else float(args.speed),
           "mode": "lockstep" if args.real_time_factor is None else "real_time"}
    if args.real_time_factor is not None:
        sim["real_time_factor"] = float(args.real_time_factor)
    skip = finished_episodes(args, n_obstacles, speed)
    if skip:  # (rclpy cannot type an empty list parameter) the simulator leaves them out, the evaluator keeps their rows
        sim["skip_episodes"] = skip
    names = [c.name for c in others]
    resets = [f"/{n}/reset" for n in names if n not in ("evaluator", "recorder")]
    if resets:  # rclpy cannot type an empty list parameter
        sim["reset_services"] = resets
    if names:
        sim["expect_nodes"] = names
    simulator = NodeSpec("simulator", "arena_sim.node",
                         [PARAMS_DIR / "simulator.yaml", PARAMS_DIR / "simulator_node.yaml"], sim)
    return [simulator] + others


def preflight(specs: list[NodeSpec]) -> None:
    """Read every node's parameters with that node's own reader (its module's
    ``read_parameters``), from the files and ``-p`` values it is about to be started with: a bad
    file or override is one line and exit 2 here, not a graph that fails seconds later."""
    from arena_sim.node_toolkit import FileParameters

    for spec in specs:
        reader = getattr(importlib.import_module(spec.module), "read_parameters", None)
        if reader is None:  # a node of someone else's: it checks its parameters when it starts
            continue
        command = node_command(spec)
        reader(FileParameters(spec.name, spec.params_files, spec.params), command[command.index("--ros-args"):])


class Launcher:
    """Runs the children, pumps their output, watches them, stops them with escalation."""

    def __init__(self, env: dict, log_dir: Path):
        self.env, self.log_dir = env, log_dir
        self.children: list[Child] = []
        self.interrupts = 0
        self._print_lock = threading.Lock()

    def on_signal(self, signum, _frame):
        self.interrupts += 1

    def start(self, spec: NodeSpec) -> Child:
        log_path = self.log_dir / f"{spec.name}.log"
        log = open(log_path, "w", encoding="utf-8")
        log.write(" ".join(node_command(spec)) + "\n")
        log.flush()
        proc = subprocess.Popen(node_command(spec), env=self.env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, start_new_session=True, text=True, errors="replace",
                                bufsize=1)
        self.say(f"[bringup] started {spec.name} (pid {proc.pid})")
        child = Child(spec, proc, log_path)
        child.pump = threading.Thread(target=self._pump, args=(child, log), daemon=True)
        child.pump.start()
        self.children.append(child)
        return child

    def _pump(self, child: Child, log) -> None:
        prefix = f"[{child.name}] "
        with log:
            for line in child.proc.stdout:
                child.tail.append(line)
                log.write(line)
                log.flush()
                self.say(prefix + one_line(line))

    def say(self, text: str) -> None:
        with self._print_lock:
            try:
                print(text, flush=True)
            except (BrokenPipeError, ValueError):
                pass

    def alive(self) -> list[Child]:
        return [c for c in self.children if c.proc.poll() is None]

    def stop(self) -> None:
        """SIGTERM every node once; escalate for the ones still running (a new Ctrl-C skips the wait)."""
        for sig, wait_s in STOP_STAGES:
            running = self.alive()
            if not running:
                break
            for c in running:
                try:
                    os.killpg(c.proc.pid, sig)  # the child leads its own session and process group
                except ProcessLookupError:
                    pass
            seen = self.interrupts
            deadline = time.monotonic() + wait_s
            while self.alive() and time.monotonic() < deadline and self.interrupts == seen:
                time.sleep(0.05)
        for c in self.children:
            try:
                c.proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                pass
            if c.pump is not None:
                c.pump.join(timeout=2.0)


def _default_domain_id() -> int:
    env = os.environ.get("ROS_DOMAIN_ID", "")
    if env.isdigit():
        return int(env)
    return random.SystemRandom().randrange(1, 101)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    launcher = Launcher({}, Path("."))
    # Handlers before any child starts: a Ctrl-C during start-up still stops cleanly. SIGHUP
    # (a closed terminal) stops the graph like SIGTERM.
    previous = {s: signal.signal(s, launcher.on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        return _run(args, launcher)
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def _run(args, launcher: Launcher) -> int:
    args.obstacles, args.speed = default_cell(args.scenario, args.obstacles, args.speed)
    try:
        check_options(args)
        from arena_sim.scenario import resolve_scenario
        from arena_sim.types import RobotParams

        _world, scenario = resolve_scenario(args.map, scenario=args.scenario, obstacles=args.obstacles,
                                            speed=args.speed, robot=RobotParams.load())
    except ArenaError as e:
        return fail(str(e))
    # The evaluator files rows under the cell as headless mode does (arena_eval.cell.CellRunner).
    n_obstacles = args.obstacles if args.obstacles is not None else scenario.n_obstacles
    speed = args.speed if args.speed is not None else float(max((g.speed for g in scenario.obstacles), default=0.0))
    if args.out is None:
        args.out = Path("results") / f"ros_{Path(str(args.map)).stem}_{args.planner}_{time.strftime('%Y%m%d-%H%M%S')}"
    args.out = args.out.resolve()
    try:
        specs = plan_nodes(args, n_obstacles, speed)
        preflight(specs)
    except ArenaError as e:  # e.g. an unreadable episodes.csv to resume, a bad parameter file
        return fail(str(e))
    log_dir = args.out / "logs"
    try:
        log_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        return fail(f"--out {args.out}: cannot create it: {e.strerror}")
    domain_id = args.domain_id if args.domain_id is not None else _default_domain_id()
    launcher.env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_LOG_DIR=str(log_dir), PYTHONUNBUFFERED="1",
                        RCUTILS_COLORIZED_OUTPUT="0",
                        ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET" if args.network else "LOCALHOST")
    # Synchronous Fast DDS publication: each hop of a lockstep step costs less CPU and latency.
    launcher.env.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    launcher.env[LAUNCHER_PID_ENV] = str(os.getpid())
    launcher.log_dir = log_dir
    skipped = specs[0].params.get("skip_episodes", [])
    mode = "lockstep" if args.real_time_factor is None else f"real time x{args.real_time_factor:g}"
    print(f"arena bringup: {args.episodes} episode(s) of {scenario.name} on {args.map}, planner {args.planner}, "
          f"seed {args.seed}, {mode}, ROS domain {domain_id}\n"
          f"  nodes:   {', '.join(s.name for s in specs)}\n"
          f"  results: {args.out}/ (episodes.csv, summary.csv, trajectories/)\n"
          f"  logs:    {log_dir}/\n"
          f"  inspect: python -m arena_sim.topic --domain-id {domain_id} list", flush=True)
    recorder = next((s for s in specs if s.name == "recorder"), None)
    if recorder is not None:
        print(f"  bag:     {recorder.params['bag']}/ (MCAP; python -m arena_eval.replay BAG --episode K)", flush=True)
    if args.resume:
        print(f"  resume:  {len(skipped)} of {args.episodes} episode(s) already in {args.out / 'episodes.csv'}: "
              "not simulated again", flush=True)
    if args.planner == "none":
        print(f"  waiting for your node on /cmd_vel (ROS_DOMAIN_ID={domain_id}, "
              f"ROS_AUTOMATIC_DISCOVERY_RANGE={launcher.env['ROS_AUTOMATIC_DISCOVERY_RANGE']})", flush=True)
    t_start = time.time()
    if launcher.interrupts:
        print("interrupted: no node was started", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    for spec in specs:
        launcher.start(spec)
    rc, message = _watch(launcher, args.out / "summary.csv", t_start)
    launcher.stop()
    if message:
        print(one_line(message), file=sys.stderr if rc else sys.stdout, flush=True)
    return rc


def _watch(launcher: Launcher, summary_csv: Path, t_start: float) -> tuple[int, str]:
    """Wait for the suite to end; return (exit code, final message)."""
    by_name = {c.name: c for c in launcher.children}
    sim = by_name["simulator"]
    evaluator = by_name.get("evaluator")
    sim_done_at = None
    while True:
        if launcher.interrupts:
            return EXIT_INTERRUPTED, "interrupted: nodes stopped"
        for c in launcher.children:
            code = c.proc.poll()
            if code is None:
                continue
            if c is sim and code == 0:
                if sim_done_at is None:
                    sim_done_at = time.monotonic()
                continue
            if sim_done_at is not None and (c is not evaluator or _fresh(summary_csv, t_start)):
                continue  # the suite is over: only the evaluator still matters
            # A signal is no error the node printed: its last line would read as the cause.
            how = f"was killed by signal {-code}" if code < 0 else f"exited with code {code}: {c.last_error()}"
            return EXIT_FAILED, f"error: node '{c.name}' {how} (log: {c.log_path})"
        if sim_done_at is not None:
            if evaluator is None or _fresh(summary_csv, t_start):
                where = f"results in {summary_csv.parent}/" if evaluator is not None else "no evaluator was started"
                return EXIT_OK, f"suite finished: {where}"
            if time.monotonic() - sim_done_at > EVALUATOR_FINISH_S:
                return EXIT_FAILED, (f"error: node 'evaluator' did not write {summary_csv} within "
                                     f"{EVALUATOR_FINISH_S:g} s of suite_end (log: {evaluator.log_path})")
        time.sleep(0.1)


def _fresh(path: Path, t_start: float) -> bool:
    try:
        return path.stat().st_mtime >= t_start - 1.0
    except OSError:
        return False


if __name__ == "__main__":
    sys.exit(main())
