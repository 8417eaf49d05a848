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

The helpers every arena node shares (parameters, per-step topics, ``run_node``) are in
``arena_sim.node_toolkit``.
"""
from __future__ import annotations

import sys
from collections import OrderedDict

from rclpy.node import Node
from std_srvs.srv import Trigger

from arena_planners.base import LocalPlanner, make_planner, params_file
from arena_sim import cdr, codec
from arena_sim.node_toolkit import (LockstepAnswers, answer_not_ready, core_parameters, core_source, errors_named,
                                    node_parameter, node_params_file, params_source, run_node, step_publisher,
                                    step_subscription)
from arena_sim.types import ROBOT_PARAMS_FILE, RobotParams

NODE_NAME = "local_planner"
MAX_PENDING = 64  # incomplete stamps kept (a lost message must not grow the buffer forever)


# Each part is decoded once, on arrival, so a malformed one is rejected before it joins a step.
# The per-step parts arrive as serialized bytes (arena_sim.cdr: rclpy would build a Python object
# per nested message); /obstacles as a PointCloud2.
_DECODE = {"odom": cdr.odom_from_bytes, "scan": cdr.scan_from_bytes,
           "subgoal": lambda data: cdr.pose_from_bytes(data, "subgoal"), "local_plan": cdr.path_from_bytes,
           "obstacles": codec.decode_obstacles}


def _stamp_of(key: str, part) -> int:
    """The stamp of a decoded part (odom: (pose, velocity, stamp); scan: a Scan; others: (value, stamp))."""
    return part.stamp if key == "scan" else part[-1]


# --- the node --------------------------------------------------------------------------
NODE_KEYS = ("planner", "robot_params", "answer_cache")


def read_parameters(node, cli_args=None) -> tuple[str, int, LocalPlanner]:
    """(planner name, answer_cache, the planner built) from a node's parameters, validated;
    ``node`` is the node or a ``FileParameters`` (bringup checks the files before any node starts)."""
    source = params_source(NODE_NAME, cli_args)
    name = node_parameter(node, "planner", "dwa", source)
    robot_path = node_parameter(node, "robot_params", str(ROBOT_PARAMS_FILE), source)
    cache = node_parameter(node, "answer_cache", 8, source)
    robot = RobotParams.load(robot_path)
    # Defaults from params/<planner>.yaml (or the file the node was started with), then
    # the node's parameters on top: the planner sees what headless mode reads.
    path = node_params_file(NODE_NAME, params_file(name), cli_args)
    overrides = core_parameters(node, NODE_KEYS)
    with errors_named(path, core_source(path, NODE_NAME, overrides)):
        return name, cache, make_planner(name, robot, path, overrides)


class LocalPlannerNode(Node):
    """Hosts ``planner`` and answers each lockstep observation once (see module docstring).

    ``answered`` counts computed commands, ``resent`` commands re-sent to duplicates,
    ``dropped`` messages rejected as malformed or stale (for tests and diagnostics).
    """

    def __init__(self, **node_kwargs):
        node_kwargs.setdefault("automatically_declare_parameters_from_overrides", True)
        super().__init__(NODE_NAME, **node_kwargs)
        name, cache, self.planner = read_parameters(self, node_kwargs.get("cli_args"))
        self._book = LockstepAnswers(cache)
        self._required = ("odom", "scan", "subgoal", "local_plan") + (
            ("obstacles",) if self.planner.needs_obstacles else ())

        self._goal = None  # the latest /goal_pose (x, y) since the last reset
        self._pending: OrderedDict[int, dict] = OrderedDict()  # stamp -> {topic key: decoded part}
        self.answered = self.resent = self.dropped = 0

        self._cmd_pub = step_publisher(self, "/cmd_vel")
        topics = {"odom": "/odom", "scan": "/scan", "subgoal": "/subgoal", "local_plan": "/local_plan"}
        if self.planner.needs_obstacles:
            topics["obstacles"] = "/obstacles"
        for key, topic in topics.items():
            step_subscription(self, topic, lambda msg, key=key: self._on_part(key, msg), raw=key != "obstacles")
        self.create_subscription(codec.TOPICS["/goal_pose"].msg_type, "/goal_pose", self._on_goal,
                                 codec.qos_for("/goal_pose"))
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.get_logger().info(f"hosting planner '{name}' (needs_obstacles={self.planner.needs_obstacles})")

    # --- callbacks ------------------------------------------------------------------------
    def _on_part(self, key: str, msg) -> None:
        try:
            part = _DECODE[key](msg)  # a bad part is rejected alone, not the whole step
        except codec.MessageError as e:
            self._reject(f"{key}: {e}")
            return
        stamp = _stamp_of(key, part)
        cached = self._book.cached(stamp)  # the /cmd_vel bytes sent
        if cached is not None:
            if key == "odom":  # the simulator re-sent step t_k: one re-send per re-sent step
                self._cmd_pub.publish(cached)
                self.resent += 1
            return
        if self._book.stale(stamp):
            self.dropped += 1
            return
        self._book.seen(stamp)
        slot = self._pending.get(stamp)
        if slot is None:
            slot = self._pending[stamp] = {}
            while len(self._pending) > MAX_PENDING:
                self._pending.popitem(last=False)
        slot[key] = part
        self._try_answer(stamp)

    def _on_goal(self, msg) -> None:
        try:
            goal = codec.decode_goal(msg)
            stamp = codec.time_to_stamp(msg.header.stamp)
        except codec.MessageError as e:
            self._reject(f"goal_pose: {e}")
            return
        self._goal, self._book.goal_stamp = goal, stamp
        for s in [s for s in self._pending if s < stamp]:  # a goal applies from its stamp on
            del self._pending[s]
        for s in sorted(self._pending):
            self._try_answer(s)

    def _on_reset(self, request, response):
        if answer_not_ready(self, (self._cmd_pub,), response):  # a recorder listed on /cmd_vel would miss the episode's first commands
            return response
        self.planner.reset()
        self._goal = None
        self._book.reset()
        self._pending.clear()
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
            obs = codec.assemble_observation(slot["odom"], slot["scan"], self._goal, slot["subgoal"],
                                             slot["local_plan"], slot.get("obstacles"))
        except codec.MessageError as e:
            self._reject(f"observation at {stamp} ns: {e}")
            return
        v, w = self.planner.compute(obs)
        cmd = cdr.command_bytes(v, w, stamp)
        self._cmd_pub.publish(cmd)
        self.answered += 1
        self._book.answered(stamp, cmd)
        for s in [s for s in self._pending if s < stamp]:  # real time: older steps are moot now
            del self._pending[s]

    def _reject(self, what: str) -> None:
        self.dropped += 1
        self.get_logger().error(f"skipping malformed message: {what}")


def main(argv: list[str] | None = None) -> int:
    return run_node(LocalPlannerNode, argv)


if __name__ == "__main__":
    sys.exit(main())
