"""The generic local-planner node ``local_planner``: hosts any registered planner by name.

    python -m arena_planners.node --ros-args --params-file params/dwa.yaml \
        -p planner:=dwa -p use_sim_time:=true

Like Nav2's controller server it does messages, timing and errors; the planner does the math
(``arena_planners.base``). Parameters: ``planner`` (a registered name), ``robot_params``
(path of the robot limits, default params/robot.yaml), ``answer_cache`` (how many answered
stamps are kept for duplicates); every other parameter belongs to the planner and is
validated by its ``Params`` dataclass (defaults from params/<planner>.yaml, overridden by
the node's parameters). An unknown key or a bad value ends the node at start with a
one-line error naming the source, the key and what is allowed (exit code 2).

Lockstep (ARCHITECTURE.md): the observation of step t_k is the set /scan, /odom, /subgoal,
/local_plan (and /obstacles for planners with ``needs_obstacles``) whose ``header.stamp``
equals t_k, plus the latest /goal_pose. Once the set is complete the node computes once and
publishes /cmd_vel (TwistStamped) stamped t_k; a duplicate /odom(t_k) (the simulator
re-sending a step) gets the cached command again, never a second computation. Older
incomplete stamps are dropped once a newer one is answered, so real-time mode (where the
simulator applies the latest command) works with the same code. ``~/reset``
(std_srvs/Trigger) calls ``planner.reset()`` and forgets goal and buffers; observations that
arrive before the next /goal_pose wait for it.

The module also holds the few helpers the arena nodes share: parameter handling
(``core_parameters``, ``node_parameter``, ``node_params_file``), per-step topics without
default QoS event handlers, and ``run_node`` (EventsExecutor polling, signals, exit codes,
clean shutdown).
"""
from __future__ import annotations

import array
import os
import signal
import sys
from collections import OrderedDict
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterable

import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import Trigger

from arena_planners.base import make_planner, params_file
from arena_sim import codec
from arena_sim.errors import ArenaError, ConfigError
from arena_sim.params import node_section, read_yaml
from arena_sim.types import ROBOT_PARAMS_FILE, RobotParams

NODE_NAME = "local_planner"
# Parameters rclpy declares itself; never passed to a core.
ROS_PARAMS = ("use_sim_time", "start_type_description_service")
MAX_PENDING = 64  # incomplete stamps kept (a lost message must not grow the buffer forever)


# --- parameters shared by the arena nodes ----------------------------------------------
def params_files(cli_args: Iterable[str] | None = None) -> list[str]:
    """The ``--params-file`` paths given on the command line (process arguments, then ``cli_args``)."""
    args = list(sys.argv) + list(cli_args or [])
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--params-file"]


def node_params_file(node_name: str, default: Path, cli_args: Iterable[str] | None = None) -> Path:
    """The last ``--params-file`` with a section for ``node_name``, else ``default``.

    The core's defaults come from that file and the node's parameters go on top, so a node
    started with the file headless mode reads sees exactly what headless mode sees.
    """
    for f in reversed(params_files(cli_args)):
        data = read_yaml(f, "parameter file")
        if isinstance(data, dict) and node_name in data:
            return Path(f)
    return default


def params_source(node_name: str, cli_args: Iterable[str] | None = None) -> str:
    """How error messages name where a node's parameters came from."""
    files = params_files(cli_args)
    return files[-1] if files else f"{node_name} parameters"


def core_source(path: Path, node_name: str, overrides: dict) -> str:
    """How errors name a core's parameters: the file, plus the ``-p`` keys that differ from it
    (rclpy hands the file's own keys over as parameters too)."""
    try:
        in_file = node_section(path, node_name) if Path(path).is_file() else {}
    except ConfigError:
        in_file = {}
    extra = sorted(k for k, v in overrides.items() if k not in in_file or in_file[k] != v)
    return str(path) + (f" with -p {', '.join(extra)}" if extra else "")


@contextmanager
def errors_named(path: Path, source: str):
    """Re-raise a ConfigError that names ``path`` as naming ``source`` instead."""
    try:
        yield
    except ConfigError as e:
        msg = str(e)
        raise ConfigError(source + msg[len(str(path)):] if msg.startswith(str(path)) else msg) from None


def _plain(value: Any) -> Any:
    # rclpy hands array parameters over as array.array; the dataclass loader wants lists.
    return list(value) if isinstance(value, (array.array, tuple)) else value


def node_parameter(node: Node, name: str, default: Any, source: str) -> Any:
    """Declare (if not yet) and read a node-only parameter; ConfigError if its type is wrong."""
    if not node.has_parameter(name):
        node.declare_parameter(name, default)
    value = _plain(node.get_parameter(name).value)
    if value is None:
        return default
    ok = isinstance(value, type(default)) and not (isinstance(value, bool) and not isinstance(default, bool))
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        value, ok = float(value), True
    if not ok:
        raise ConfigError(f"{source}: key '{name}' = {value!r} must be of type {type(default).__name__}")
    return value


def core_parameters(node: Node, node_keys: Iterable[str]) -> dict:
    """The node's parameters that belong to its core: all but rclpy's own and ``node_keys``."""
    skip = set(ROS_PARAMS) | set(node_keys)
    return {name: _plain(p.value) for name, p in node.get_parameters_by_prefix("").items()
            if name not in skip and not name.startswith("qos_overrides.")}


# --- per-step topics --------------------------------------------------------------------
def step_subscription(node: Node, topic: str, callback):
    """Subscribe a per-step topic of the table (QoS from the codec) without rclpy's default QoS
    event handlers: each handler is a waitable that every executor wake-up walks, about a
    third of a message's executor cost here. Both ends use the codec's profiles, so the
    incompatible-QoS warning they would give cannot fire; latched topics keep them."""
    return node.create_subscription(codec.TOPICS[topic].msg_type, topic, callback, codec.qos_for(topic),
                                    event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))


def step_publisher(node: Node, topic: str):
    """Publisher of a per-step topic, without default QoS event handlers (see step_subscription)."""
    return node.create_publisher(codec.TOPICS[topic].msg_type, topic, codec.qos_for(topic),
                                 event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


POLL_S = 0.1  # spin_once timeout: how soon a stop signal is seen when no message comes


def run_node(make_node, argv: list[str] | None = None, executor: str = "events") -> int:
    """Spin the node ``make_node()`` until SIGINT / SIGTERM; exit code 2 for an ArenaError at start.

    ``executor``: ``events`` (rclpy's C++ EventsExecutor, 2-4x less executor time per lockstep
    message than ``single``, the SingleThreadedExecutor). EventsExecutor.spin() never returns
    in this rclpy and rclpy's signal handlers do not stop it, so the node installs its own
    SIGINT/SIGTERM handlers (a signal only sets a flag, no KeyboardInterrupt inside a
    callback, and it also overrides the SIGINT a non-interactive shell's child inherits as
    ignored) and polls spin_once: a signal stops the node within ``POLL_S``.
    """
    stop: list[int] = []
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda signum, _frame: stop.append(signum))
    # Fast DDS sends in the publishing thread (no sender-thread wake-up per message); read
    # when rclpy initialises. The launcher sets it too; here for nodes started by hand.
    os.environ.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    rclpy.init(args=sys.argv if argv is None else argv, signal_handler_options=SignalHandlerOptions.NO)
    node = spinner = None
    rc = 0
    try:
        node = make_node()
        if executor == "events":
            from rclpy.experimental import EventsExecutor
            spinner = EventsExecutor()
        else:
            spinner = SingleThreadedExecutor()
        spinner.add_node(node)
        context = node.context
        while not stop and context.ok():
            spinner.spin_once(timeout_sec=POLL_S)
    except ArenaError as e:
        print(f"error: {e}", file=sys.stderr)
        rc = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if spinner is not None:
            spinner.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


# Each part is decoded once on arrival to reject a malformed one before it joins a step.
_VALIDATE = {"odom": codec.decode_odom, "scan": codec.decode_scan, "subgoal": codec.decode_subgoal,
             "local_plan": codec.decode_path, "obstacles": codec.decode_obstacles}


# --- the node --------------------------------------------------------------------------
class LocalPlannerNode(Node):
    """Hosts ``planner`` and answers each lockstep observation once (see module docstring).

    ``answered`` counts computed commands, ``resent`` commands re-sent to duplicates,
    ``dropped`` messages rejected as malformed or stale (for tests and diagnostics).
    """

    NODE_KEYS = ("planner", "robot_params", "answer_cache")

    def __init__(self, **node_kwargs):
        node_kwargs.setdefault("automatically_declare_parameters_from_overrides", True)
        super().__init__(NODE_NAME, **node_kwargs)
        source = params_source(NODE_NAME, node_kwargs.get("cli_args"))
        name = node_parameter(self, "planner", "dwa", source)
        robot_path = node_parameter(self, "robot_params", str(ROBOT_PARAMS_FILE), source)
        self._cache_size = max(1, node_parameter(self, "answer_cache", 8, source))
        robot = RobotParams.load(robot_path)
        # Defaults from params/<planner>.yaml (or the file the node was started with), then
        # the node's parameters on top: the planner sees what headless mode reads.
        path = node_params_file(NODE_NAME, params_file(name), node_kwargs.get("cli_args"))
        overrides = core_parameters(self, self.NODE_KEYS)
        with errors_named(path, core_source(path, NODE_NAME, overrides)):
            self.planner = make_planner(name, robot, path, overrides)
        self._required = ("odom", "scan", "subgoal", "local_plan") + (
            ("obstacles",) if self.planner.needs_obstacles else ())

        self._goal = None  # the latest /goal_pose message since the last reset
        self._goal_stamp = 0
        self._floor = -1  # stamps <= floor are stale (answered, or from before the reset)
        self._newest = -1  # newest stamp seen
        self._pending: OrderedDict[int, dict] = OrderedDict()  # stamp -> {topic key: msg}
        self._answers: OrderedDict[int, Any] = OrderedDict()  # stamp -> TwistStamped sent
        self.answered = self.resent = self.dropped = 0

        self._cmd_pub = step_publisher(self, "/cmd_vel")
        topics = {"odom": "/odom", "scan": "/scan", "subgoal": "/subgoal", "local_plan": "/local_plan"}
        if self.planner.needs_obstacles:
            topics["obstacles"] = "/obstacles"
        for key, topic in topics.items():
            step_subscription(self, topic, lambda msg, key=key: self._on_part(key, msg))
        self.create_subscription(codec.TOPICS["/goal_pose"].msg_type, "/goal_pose", self._on_goal,
                                 codec.qos_for("/goal_pose"))
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.get_logger().info(f"hosting planner '{name}' (needs_obstacles={self.planner.needs_obstacles})")

    # --- callbacks ------------------------------------------------------------------------
    def _on_part(self, key: str, msg) -> None:
        try:
            stamp = codec.time_to_stamp(msg.header.stamp)
            _VALIDATE[key](msg)  # a bad part is rejected alone, not the whole step
        except codec.MessageError as e:
            self._reject(f"{key}: {e}")
            return
        cached = self._answers.get(stamp)
        if cached is not None:
            if key == "odom":  # the simulator re-sent step t_k: one re-send per re-sent step
                self._cmd_pub.publish(cached)
                self.resent += 1
            return
        if stamp <= self._floor or stamp < self._goal_stamp:
            self.dropped += 1
            return
        self._newest = max(self._newest, stamp)
        slot = self._pending.get(stamp)
        if slot is None:
            slot = self._pending[stamp] = {}
            while len(self._pending) > MAX_PENDING:
                self._pending.popitem(last=False)
        slot[key] = msg
        self._try_answer(stamp)

    def _on_goal(self, msg) -> None:
        try:
            codec.decode_goal(msg)
            stamp = codec.time_to_stamp(msg.header.stamp)
        except codec.MessageError as e:
            self._reject(f"goal_pose: {e}")
            return
        self._goal, self._goal_stamp = msg, stamp
        for s in [s for s in self._pending if s < stamp]:  # a goal applies from its stamp on
            del self._pending[s]
        for s in sorted(self._pending):
            self._try_answer(s)

    def _on_reset(self, request, response):
        self.planner.reset()
        self._goal, self._goal_stamp = None, 0
        # Whatever arrives later stamped up to the newest stamp seen belongs to the old episode
        # (a new episode's stamps continue after the last one).
        self._floor = max(self._floor, self._newest)
        self._pending.clear()
        self._answers.clear()
        response.success = True
        response.message = f"{self.planner.name} reset"
        return response

    # --- the step -------------------------------------------------------------------------
    def _try_answer(self, stamp: int) -> None:
        slot = self._pending.get(stamp)
        if self._goal is None or slot is None or any(k not in slot for k in self._required):
            return
        del self._pending[stamp]
        try:
            obs = codec.observation_from_messages(slot["odom"], slot["scan"], self._goal, slot["subgoal"],
                                                  slot["local_plan"], slot.get("obstacles"))
        except codec.MessageError as e:
            self._reject(f"observation at {stamp} ns: {e}")
            return
        v, w = self.planner.compute(obs)
        cmd = codec.encode_command(v, w, stamp)
        self._cmd_pub.publish(cmd)
        self.answered += 1
        self._answers[stamp] = cmd
        while len(self._answers) > self._cache_size:
            self._answers.popitem(last=False)
        self._floor = max(self._floor, stamp)
        for s in [s for s in self._pending if s < stamp]:  # real time: older steps are moot now
            del self._pending[s]

    def _reject(self, what: str) -> None:
        self.dropped += 1
        self.get_logger().error(f"skipping malformed message: {what}")


def main(argv: list[str] | None = None) -> int:
    return run_node(LocalPlannerNode, argv)


if __name__ == "__main__":
    sys.exit(main())
