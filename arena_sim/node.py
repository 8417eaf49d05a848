"""The simulator node ``simulator``: the simulator core on the topics of ARCHITECTURE.md.

    python -m arena_sim.node --ros-args --params-file params/simulator.yaml \
        --params-file params/simulator_node.yaml -p episodes:=5 -p obstacles:=10

Publishes /clock, /map (latched), /odom, /scan, /obstacles (PointCloud2), /goal_pose
(latched), /arena/events (reliable, keep_all, transient_local) and /obstacles/markers
(only while someone subscribes); subscribes /cmd_vel (TwistStamped). It owns time: every
stamp is the core's integer-nanosecond sim time (it never uses ``use_sim_time`` itself).

It runs a suite of ``episodes`` episodes; episode k uses the seed
``SeedSequence([seed, cell_index, k])`` (arena_sim.seeds), as headless mode does. Then it
publishes ``suite_end``, waits until every event is acknowledged, and exits 0. Episodes in
``skip_episodes`` (those a resumed run finished before; the launcher's ``--resume`` passes
them) are not simulated; the others keep their index and so their seed.

Lockstep (``mode: lockstep``, ARCHITECTURE.md "Time and lockstep"):
- start once every node of ``expect_nodes`` is in the graph with all its subscriptions to
  our topics matched, /cmd_vel has a publisher (``expect_cmd_publisher``) and every
  service of ``reset_services`` is available;
- per episode: call each reset service (async), wait for every answer, publish
  ``episode_start``, /goal_pose, then the first observation; an answer "not ready: ..."
  (a node whose own publishers are not matched yet) is asked again after ``resend_s``;
- step k: publish /odom, /scan, /clock, /obstacles stamped t_k; the /cmd_vel whose
  header.stamp == t_k steps the core, any other stamp is dropped; without an answer for
  ``resend_s`` (1 s wall) the same step is re-sent; after ``lockstep_stall_s`` the episode
  ends ``stalled`` and the node exits 1 with an error naming the missing answer;
- a terminal observation (goal, timeout) awaits no command.
Real time (``mode: real_time``): a wall timer steps every control_dt / real_time_factor
with the latest /cmd_vel; a command older than ``cmd_timeout`` (sim seconds since it
arrived) becomes a stop.

Nothing blocks inside a callback: reset calls are ``call_async`` with done-callbacks and
a wall-clock timer does the waiting, re-sending and stall checks.
Exit codes: 0 suite done, 1 stalled or a reset refused, 2 bad parameters (one line).
"""
from __future__ import annotations

import array
import sys
import time
from dataclasses import dataclass, fields

from rclpy.duration import Duration
from rclpy.node import Node
from std_srvs.srv import Trigger

from arena_sim import cdr, codec
from arena_sim.errors import ConfigError, one_line
from arena_sim.events import suite_end_event
from arena_sim.node_toolkit import NOT_READY, ROS_PARAMS, params_files, run_node
from arena_sim.params import PARAMS_DIR, from_mapping, node_section, param
from arena_sim.seeds import episode_seed
from arena_sim.types import RobotParams

NODE_NAME = "simulator"
NODE_PARAMS_FILE = PARAMS_DIR / "simulator_node.yaml"
CORE_PARAMS_FILE = PARAMS_DIR / "simulator.yaml"
TICK_S = 0.05  # wall-clock period of the waiting / re-send / stall checks
# Topics the simulator publishes every step (markers only while subscribed).
STEP_TOPICS = ("/odom", "/scan", "/clock", "/obstacles")

WAITING, RESETTING, AWAITING, RUNNING_RT, FINISHED = "waiting", "resetting", "awaiting", "running", "finished"


@dataclass(frozen=True)
class SimNodeParams:
    """The node's own keys (params/simulator_node.yaml); the core's are SimParams (simulator.yaml)."""

    mode: str = param("lockstep", choices=("lockstep", "real_time"), help="lockstep or wall-clock stepping")
    real_time_factor: float = param(1.0, 0.01, 1000.0, help="real time: sim seconds per wall second")
    cmd_timeout: float = param(0.5, 0.0, 3600.0, help="real time: a command older than this [sim s] is a stop")
    lockstep_stall_s: float = param(60.0, 0.1, 1e6, help="wall seconds without an answer before giving up")
    resend_s: float = param(1.0, 0.01, 3600.0, help="lockstep: re-send a step after this many wall seconds")
    reset_services: tuple[str, ...] = param((), help="Trigger services called before each episode")
    expect_nodes: tuple[str, ...] = param((), help="nodes whose subscriptions must be matched before the start")
    expect_cmd_publisher: bool = param(True, help="wait for a /cmd_vel publisher before the start")
    episodes: int = param(20, 1, 10**7, help="episodes in the suite")
    skip_episodes: tuple[int, ...] = param((), help="episode indices not to simulate (finished in a resumed run)")
    seed: int = param(1, 0, None, help="suite seed")
    cell_index: int = param(0, 0, None, help="cell index in a suite grid (episode seeds)")
    map: str = param("office", help="shipped map name or map_server YAML path")
    scenario: str = param("", help="scenario YAML; empty: the map's obstacles_<N>.yaml or a random one")
    obstacles: int = param(-1, -1, 100000, help="dynamic obstacles; -1: the scenario's (10 without one)")
    speed: float = param(-1.0, -1.0, 100.0, help="obstacle speed [m/s]; -1: the scenario's (0.2 without one)")
    executor: str = param("events", choices=("events", "single"),
                          help="rclpy executor of `python -m arena_sim.node`: events (C++, faster) or single")

    def __post_init__(self):
        for name in self.reset_services:
            if not name.startswith("/"):
                raise ValueError(f"key 'reset_services' entry {name!r} must be an absolute service name")
        for k in self.skip_episodes:
            if not 0 <= k < self.episodes:
                raise ValueError(f"key 'skip_episodes' entry {k} must be an episode index in [0, {self.episodes})")


def split_parameters(values: dict, source: str):
    """Node parameters -> (SimNodeParams, SimParams): each key goes to the dataclass that has it.

    The shipped files are the base (so a node started without them sees what headless mode
    sees); ROS parameters go on top. Unknown keys raise ConfigError naming both key sets.
    """
    from arena_sim.simulation import SimParams

    node_keys = {f.name for f in fields(SimNodeParams)}
    core_keys = {f.name for f in fields(SimParams)}
    node_map = node_section(NODE_PARAMS_FILE, NODE_NAME)
    core_map = node_section(CORE_PARAMS_FILE, NODE_NAME)
    for key, value in values.items():
        if key in ROS_PARAMS or key.startswith("qos_overrides."):
            continue
        if key in node_keys:
            # (rclpy hands integer and float arrays over as array.array)
            node_map[key] = list(value) if isinstance(value, (list, tuple, array.array)) else value
        elif key in core_keys:
            core_map[key] = value
        else:
            raise ConfigError(f"{source}: unknown key '{key}' (allowed: {', '.join(sorted(node_keys | core_keys))})")
    return from_mapping(SimNodeParams, node_map, source), from_mapping(SimParams, core_map, source)


def read_parameters(node, cli_args=None, argv=None):
    """(SimNodeParams, SimParams) from a node's parameters, validated; ``node`` is the node or a
    ``FileParameters`` (bringup checks the files before any node starts)."""
    source = ", ".join(params_files(cli_args, argv)) or "simulator parameters"
    values = {name: p.value for name, p in node.get_parameters_by_prefix("").items()}
    if values.get("use_sim_time"):
        raise ConfigError(f"{source}: key 'use_sim_time' must be false for the simulator (it publishes /clock "
                          "and its own timers run on wall time)")
    return split_parameters(values, source)


class SimulatorNode(Node):
    """See the module docstring. Read-only after the run: ``finished``, ``error``, ``steps``,
    ``resends``, ``dropped`` (commands with another stamp or malformed), ``episodes_done``."""

    def __init__(self, argv: list[str] | None = None, **node_kwargs):
        node_kwargs.setdefault("automatically_declare_parameters_from_overrides", True)
        try:
            super().__init__(NODE_NAME, **node_kwargs)
        except ValueError as e:  # rclpy cannot type an empty list parameter
            raise ConfigError(f"simulator parameters: {e} (omit a key instead of giving it an empty list)") from None
        self.cfg, sim_params = read_parameters(self, node_kwargs.get("cli_args"), argv)
        cfg = self.cfg

        from arena_sim.scenario import default_cell, resolve_scenario
        from arena_sim.simulation import Simulation

        self._episode_seed = episode_seed
        self.robot = RobotParams.load()
        obstacles, speed = default_cell(cfg.scenario, None if cfg.obstacles < 0 else cfg.obstacles,
                                        None if cfg.speed < 0 else cfg.speed)
        self.world, self.scenario = resolve_scenario(cfg.map, cfg.scenario or None, obstacles, speed, self.robot)
        self.sim = Simulation(self.world, self.scenario, self.robot, sim_params)

        self._pubs = {t: self.create_publisher(codec.TOPICS[t].msg_type, t, codec.qos_for(t))
                      for t in ("/clock", "/map", "/odom", "/scan", "/obstacles", "/obstacles/markers",
                                "/goal_pose", "/arena/events")}
        self._step_pubs = [self._pubs[t] for t in STEP_TOPICS]
        dt = self.robot.control_dt
        # /odom, /scan and /clock go out as serialized bytes, /cmd_vel comes in as bytes (arena_sim.cdr:
        # no rclpy message objects to build per step).
        self._encoders = [cdr.odom_bytes, lambda o: cdr.scan_bytes(o, dt),
                          lambda o: cdr.clock_bytes(o.stamp), lambda o: codec.encode_obstacles(o.obstacles, o.stamp)]
        self._cmd_sub = self.create_subscription(codec.TOPICS["/cmd_vel"].msg_type, "/cmd_vel", self._on_cmd,
                                                 codec.qos_for("/cmd_vel"), raw=True)
        self._reset_clients = {name: self.create_client(Trigger, name) for name in cfg.reset_services}

        self.finished = False
        self.error: str | None = None
        self.steps = self.resends = self.dropped = self.episodes_done = 0
        self._phase = WAITING
        self._skip = frozenset(cfg.skip_episodes)
        self._episode = 0
        self._suite_wall = None
        self._step_index = 0
        self._phase_since = time.monotonic()
        self._last_report = self._phase_since
        self._reset_pending: set[str] = set()
        self._not_ready: dict[str, str] = {}  # reset service -> its last "not ready: ..." answer
        self._reset_sent = 0.0
        self._await_stamp = -1
        self._sent_at = self._first_sent = 0.0
        self._cached: list = []
        self._latest_cmd: tuple[float, float, int] | None = None
        self._cmd_timeout_ns = int(round(cfg.cmd_timeout * 1e9))

        self._pubs["/map"].publish(codec.encode_map(self.world, self.sim.stamp))
        self._pubs["/clock"].publish(codec.encode_clock(self.sim.stamp))
        self.create_timer(TICK_S, self._tick)  # wall clock: this node never uses sim time
        self._rt_timer = None
        if cfg.mode == "real_time":
            self._rt_timer = self.create_timer(self.robot.control_dt / cfg.real_time_factor, self._rt_tick)
            self._rt_timer.cancel()
        self.get_logger().info(
            f"{cfg.mode}: {cfg.episodes} episode(s) of {self.scenario.name} on {self.world.name} "
            f"(seed {cfg.seed}, cell {cfg.cell_index}); waiting for "
            f"{', '.join(cfg.expect_nodes) or 'no nodes'}{' and a /cmd_vel publisher' if cfg.expect_cmd_publisher else ''}")

    # --- start: the graph is matched -----------------------------------------------------
    def graph_missing(self) -> list[str]:
        """What the start still waits for (empty when the suite can begin)."""
        missing = []
        expected = set(self.cfg.expect_nodes)
        present = {name for name, _ns in self.get_node_names_and_namespaces()}
        missing += [f"node '{n}' is not in the graph" for n in self.cfg.expect_nodes if n not in present]
        for topic, pub in self._pubs.items():
            if topic == "/obstacles/markers" or not expected:
                continue
            need = sum(1 for i in self.get_subscriptions_info_by_topic(topic) if i.node_name in expected)
            have = pub.get_subscription_count()
            if have < need:
                missing.append(f"{topic}: {have} of {need} subscriptions matched")
        # With every episode finished before (--resume), nothing will need a command: no wait
        # for a driver that a user may not have started.
        left = len(set(range(self.cfg.episodes)) - self._skip)
        if self.cfg.expect_cmd_publisher and left and self._cmd_sub.get_publisher_count() < 1:
            missing.append("no publisher on /cmd_vel")
        missing += [f"service {n} is not available" for n, c in self._reset_clients.items() if not c.service_is_ready()]
        return missing

    # --- episodes ------------------------------------------------------------------------
    def _start_episode(self) -> None:
        """Reset the graph for the next episode not in ``skip_episodes``; the suite's end if none is left."""
        skipped = []
        while self._episode in self._skip:
            skipped.append(self._episode)
            self._episode += 1
        if skipped:
            self.get_logger().info(f"episode(s) {', '.join(map(str, skipped))} finished before: not simulated")
        if self._episode >= self.cfg.episodes:
            self._end_suite()
            return
        self._phase = RESETTING
        self._phase_since = self._reset_sent = time.monotonic()
        self._reset_pending = set(self._reset_clients)
        self._not_ready.clear()  # an earlier episode's answers say nothing about this one's
        for name in sorted(self._reset_pending):
            self._call_reset(name)
        if not self._reset_pending:
            self._begin_episode()

    def _call_reset(self, name: str) -> None:
        episode = self._episode
        future = self._reset_clients[name].call_async(Trigger.Request())
        future.add_done_callback(lambda f: self._on_reset_answer(f, name, episode))

    def _on_reset_answer(self, future, name: str, episode: int) -> None:
        if self._phase != RESETTING or episode != self._episode or name not in self._reset_pending:
            return  # a late answer to a re-sent call
        if future.exception() is not None or future.result() is None:
            return  # the re-send keeps trying until the stall limit
        answer = future.result()
        if not answer.success and answer.message.startswith(NOT_READY):
            # Its publishers are not matched yet: ask again with the next re-send, and name
            # the reason if the stall limit comes first.
            self._not_ready[name] = answer.message
            return
        if not answer.success:
            self._fail(f"reset service {name} refused the reset of episode {episode}: {answer.message}")
            return
        self._reset_pending.discard(name)
        if not self._reset_pending:
            self._begin_episode()

    def _begin_episode(self) -> None:
        seed = self._episode_seed(self.cfg.seed, self.cfg.cell_index, self._episode)
        obs, events = self.sim.reset(seed, self._episode)
        if self._suite_wall is None:  # the suite's clock starts after the first reset (numba compiles there)
            self._suite_wall, self._suite_cpu = time.monotonic(), time.process_time()
        self._publish_events(events)
        self._pubs["/goal_pose"].publish(codec.encode_goal(obs.goal, obs.stamp))
        self._latest_cmd = None
        self._step_index = 0
        if self.cfg.mode == "real_time":
            self._phase = RUNNING_RT
            self._send_observation(obs)
            self._rt_timer.reset()
        else:
            self._phase = AWAITING
            self._send_observation(obs)

    def _send_observation(self, obs) -> None:
        t = obs.stamp
        # A topic nobody subscribes to is skipped: converting a message costs more than the step.
        sent = []
        for pub, encode in zip(self._step_pubs, self._encoders):
            if pub.get_subscription_count() > 0:
                msg = encode(obs)
                pub.publish(msg)
                sent.append((pub, msg))
        markers = self._pubs["/obstacles/markers"]
        if markers.get_subscription_count() > 0:
            markers.publish(codec.obstacle_markers(obs.obstacles, t))
        self._cached = sent
        self._await_stamp = t
        self._sent_at = self._first_sent = time.monotonic()

    def _publish_events(self, events) -> None:
        pub = self._pubs["/arena/events"]
        for ev in events:
            pub.publish(codec.encode_event(ev))
            if ev.get("type") == "episode_end":
                self._log_episode_end(ev)

    def _log_episode_end(self, ev: dict) -> None:
        self.get_logger().info(
            f"episode {ev['episode'] + 1}/{self.cfg.episodes}: {ev['reason']} after {ev['time_s']:.1f} s, "
            f"path {ev['path_m']:.2f} m, {ev['collisions']} collision(s)")

    def _step(self, v: float, w: float) -> None:
        obs, events = self.sim.step(v, w)
        self.steps += 1
        self._step_index += 1
        self._publish_events(events)
        self._send_observation(obs)  # the terminal observation too (viewers), but it awaits no command
        if self.sim.done:
            self._end_episode()

    def _end_episode(self) -> None:
        if self._rt_timer is not None:
            self._rt_timer.cancel()
        self.episodes_done += 1
        self._episode += 1
        self._start_episode()

    def _end_suite(self) -> None:
        self._publish_events([suite_end_event(self.episodes_done, self.sim.stamp)])
        if self._suite_wall is None:  # every episode was skipped
            self._suite_wall, self._suite_cpu = time.monotonic(), time.process_time()
        wall = time.monotonic() - self._suite_wall
        cpu_ms = (time.process_time() - self._suite_cpu) * 1e3 / max(self.steps, 1)
        self.get_logger().info(f"suite finished: {self.episodes_done} episode(s), {self.steps} steps in {wall:.1f} s "
                               f"({self.steps / max(wall, 1e-9):.0f} steps/s, {cpu_ms:.3f} ms CPU/step here), "
                               f"{self.resends} re-sent, {self.dropped} command(s) dropped")
        self._phase = FINISHED
        self.finished = True

    def _fail(self, message: str) -> None:
        if self._rt_timer is not None:
            self._rt_timer.cancel()
        self.error = message
        self._phase = FINISHED
        self.finished = True
        self.get_logger().error(message)

    # --- callbacks -----------------------------------------------------------------------
    def _on_cmd(self, msg) -> None:
        try:
            v, w, stamp = cdr.command_from_bytes(msg)
        except codec.MessageError as e:
            self.dropped += 1
            self.get_logger().error(f"dropped /cmd_vel: {e}", throttle_duration_sec=5.0)
            return
        if self._phase == RUNNING_RT:
            self._latest_cmd = (v, w, self.sim.stamp)  # its age counts from arrival, in sim time
        elif self._phase == AWAITING and stamp == self._await_stamp:
            self._step(v, w)
        else:
            self.dropped += 1  # a duplicate, a late answer, or a command between episodes

    def _rt_tick(self) -> None:
        if self._phase != RUNNING_RT:
            return
        cmd = self._latest_cmd
        if cmd is None or self.sim.stamp - cmd[2] > self._cmd_timeout_ns:
            v, w = 0.0, 0.0  # no fresh command: stop, as a real base does
        else:
            v, w = cmd[0], cmd[1]
        self._step(v, w)

    def _tick(self) -> None:
        now = time.monotonic()
        cfg = self.cfg
        if self._phase == WAITING:
            missing = self.graph_missing()
            if not missing:
                self.get_logger().info("graph matched: starting the suite")
                self._start_episode()
            elif now - self._phase_since > cfg.lockstep_stall_s:
                self._fail(f"graph not ready after {cfg.lockstep_stall_s:g} s: {'; '.join(missing)}")
            elif now - self._last_report > 5.0:
                self._last_report = now
                self.get_logger().info(f"waiting: {'; '.join(missing)}")
        elif self._phase == RESETTING:
            if now - self._phase_since > cfg.lockstep_stall_s:
                not_ready = [f"{n}: {m}" for n, m in sorted(self._not_ready.items()) if n in self._reset_pending]
                self._fail(f"no answer from reset service(s) {', '.join(sorted(self._reset_pending))} "
                           f"for episode {self._episode} within {cfg.lockstep_stall_s:g} s"
                           + (f" ({'; '.join(not_ready)})" if not_ready else ""))
            elif now - self._reset_sent > cfg.resend_s:
                self._reset_sent = now
                for name in sorted(self._reset_pending):
                    self._call_reset(name)
        elif self._phase == AWAITING:
            if now - self._first_sent > cfg.lockstep_stall_s:
                self._publish_events([self.sim.end("stalled")])
                publishers = self._cmd_sub.get_publisher_count()
                present = {name for name, _ns in self.get_node_names_and_namespaces()}
                gone = [n for n in cfg.expect_nodes if n not in present]
                self._fail(f"stalled: no /cmd_vel stamped {self._await_stamp} ns (episode {self._episode}, "
                           f"step {self._step_index}) within {cfg.lockstep_stall_s:g} s; "
                           f"/cmd_vel publishers: {publishers}"
                           + (f"; gone from the graph: {', '.join(gone)}" if gone else ""))
            elif now - self._sent_at > cfg.resend_s:
                self._sent_at = now
                self.resends += 1
                for pub, msg in self._cached:
                    pub.publish(msg)

    def flush_events(self, timeout_s: float = 10.0) -> bool:
        """Wait (outside any callback) until every subscriber acknowledged every event."""
        return self._pubs["/arena/events"].wait_for_all_acked(Duration(seconds=timeout_s))


def _finish(node: SimulatorNode) -> int:
    rc = 0
    if node.error is not None:
        print(f"error: {one_line(node.error)}", file=sys.stderr)
        rc = 1
    if node.finished and not node.flush_events():
        node.get_logger().warn("not every subscriber acknowledged the events within 10 s")
    return rc


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    return run_node(lambda: SimulatorNode(argv), argv, executor=lambda node: node.cfg.executor,
                    done=lambda node: node.finished, finish=_finish)


if __name__ == "__main__":
    sys.exit(main())
