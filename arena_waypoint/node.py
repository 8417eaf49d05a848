"""The intermediate-planner node ``waypoint_generator``: answers /odom(t_k) with /subgoal(t_k)
and /local_plan(t_k), getting global plans over GetPlan.

    python -m arena_waypoint.node --ros-args --params-file params/waypoint.yaml -p use_sim_time:=true

Per observation t_k it runs the step order of the contract (the headless loop,
``arena_eval.episode.waypoint_step``, runs the same one)::

    reason = wg.needs_plan(pose(t_k), t_k)
    if reason: path = GetPlan(start = pose(t_k) stamped t_k, goal)
               if path: wg.set_plan(path, t_k) else: wg.plan_failed(t_k)
               a `replan` event unless reason == "initial"
    subgoal, local_plan = wg.update(pose(t_k), t_k)

GetPlan goes through ``call_async``; the answer is published from the done-callback, so
nothing blocks in a callback. An empty plan (unreachable goal) keeps the old plan and
the next request waits t_lim; without a plan, ``update`` answers the goal and [robot, goal].

Topics: /odom, /goal_pose (reliable, transient_local) in; /subgoal, /local_plan out;
/arena/events (reliable, keep_all, transient_local) both ways: ``replan`` events out, and
the simulator's ``episode_start`` events in, to learn the episode index a replan belongs to
(a replan waits, unpublished, until the start of its episode is known), and the
``episode_end`` events, whose terminal observation (same stamp) awaits no answer. Lockstep
robustness: a duplicate /odom(t_k) gets the cached answer again; a duplicate that arrives
while t_k's plan is in flight is ignored. ``~/reset`` (std_srvs/Trigger) forgets goal, plan
and buffers (it answers "not ready: ..." while a subscription the graph lists on its topics is
not matched yet, and the simulator calls again); observations before the next /goal_pose wait
for it, and only the newest waits (an unanswered older stamp is moot once a newer one is there,
in lockstep and in real time).

Parameters: the ``WaypointParams`` keys (defaults from params/waypoint.yaml or the
``--params-file`` with a ``waypoint_generator`` section); node-only ``plan_retry_s`` (wall
seconds after which an unanswered GetPlan is sent again) and ``answer_cache``.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
from nav_msgs.srv import GetPlan
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from std_srvs.srv import Trigger

from arena_sim import cdr, codec
from arena_sim.errors import PlanningError
from arena_sim.events import replan_event
from arena_sim.node_toolkit import (LockstepAnswers, answer_not_ready, core_parameters, core_source, errors_named,
                                    node_parameter, node_params_file, params_source, run_node, step_publisher,
                                    step_subscription)
from arena_sim.params import load_params
from arena_waypoint.waypoint import PARAMS_FILE, PARAMS_NODE, WaypointGenerator, WaypointParams

NODE_NAME = PARAMS_NODE  # "waypoint_generator"
GET_PLAN = "/global_planner/get_plan"
MAX_EPISODE_STARTS = 16


@dataclass
class _PlanRequest:
    stamp: int
    pose: np.ndarray
    reason: str
    epoch: int
    future: Future | None = None  # None until the service is there
    sent_at: int = 0  # wall ns


NODE_KEYS = ("plan_retry_s", "answer_cache")


def read_parameters(node, cli_args=None) -> tuple[float, int, WaypointParams]:
    """(plan_retry_s, answer_cache, core parameters) from a node's parameters, validated;
    ``node`` is the node or a ``FileParameters`` (bringup checks the files before any node starts)."""
    source = params_source(NODE_NAME, cli_args)
    retry_s = node_parameter(node, "plan_retry_s", 1.0, source)
    cache = node_parameter(node, "answer_cache", 8, source)
    path = node_params_file(NODE_NAME, PARAMS_FILE, cli_args)
    overrides = core_parameters(node, NODE_KEYS)
    with errors_named(path, core_source(path, NODE_NAME, overrides)):
        return retry_s, cache, load_params(WaypointParams, path, NODE_NAME, overrides)


class WaypointNode(Node):
    """See the module docstring. Counters: ``answered``, ``resent``, ``replans``, ``plan_failures``."""

    def __init__(self, **node_kwargs):
        node_kwargs.setdefault("automatically_declare_parameters_from_overrides", True)
        super().__init__(NODE_NAME, **node_kwargs)
        retry_s, cache, params = read_parameters(self, node_kwargs.get("cli_args"))
        self._retry_ns = int(retry_s * 1e9)
        self._book = LockstepAnswers(cache)
        self.wg = WaypointGenerator(params)

        self._goal: np.ndarray | None = None
        self._waiting: tuple[int, np.ndarray] | None = None  # the newest unanswered observation
        self._inflight: _PlanRequest | None = None
        self._epoch = 0  # bumped by reset and new goals: late plan answers of before are ignored
        self._episode_starts: list[tuple[int, int]] = []  # (stamp, episode) of episode_start events
        self._episode_floor = -1  # the current episode's start is stamped after this
        self._unsent_events: list[dict] = []  # replans whose episode is not known yet
        self._terminal_stamps: set[int] = set()  # stamps of episode_end events (exact match)
        self.answered = self.resent = self.replans = self.plan_failures = 0
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)

        self._sub_pub = step_publisher(self, "/subgoal")
        self._plan_pub = step_publisher(self, "/local_plan")
        self._event_pub = self.create_publisher(codec.TOPICS["/arena/events"].msg_type, "/arena/events",
                                                codec.qos_for("/arena/events"))
        step_subscription(self, "/odom", self._on_odom, raw=True)  # bytes: see arena_sim.cdr
        self.create_subscription(codec.TOPICS["/goal_pose"].msg_type, "/goal_pose", self._on_goal,
                                 codec.qos_for("/goal_pose"))
        self.create_subscription(codec.TOPICS["/arena/events"].msg_type, "/arena/events", self._on_event,
                                 codec.qos_for("/arena/events"))
        self._cli = self.create_client(GetPlan, GET_PLAN)
        self.create_service(Trigger, "~/reset", self._on_reset)
        # Wall clock: with sim time stopped in lockstep, a sim-time timer would never fire.
        # It runs only while a GetPlan is outstanding (a timer wakes the executor every period).
        self._retry_timer = self.create_timer(0.05, self._on_retry_timer, clock=self._wall, autostart=False)

    # --- inputs ---------------------------------------------------------------------------
    def _on_odom(self, msg) -> None:
        try:
            pose, _, stamp = cdr.odom_from_bytes(msg)
        except codec.MessageError as e:
            self.get_logger().error(f"skipping malformed /odom: {e}")
            return
        cached = self._book.cached(stamp)  # (subgoal, local_plan) bytes sent
        if cached is not None:  # the simulator re-sent step t_k
            self._publish(*cached)
            self.resent += 1
            return
        if self._inflight is not None and self._inflight.stamp == stamp:
            return  # its answer comes with the plan
        if stamp in self._terminal_stamps:
            return
        if self._book.stale(stamp):
            return  # answered already, or from before this goal
        self._book.seen(stamp)
        if self._waiting is None or stamp >= self._waiting[0]:
            self._waiting = (stamp, pose)
        self._drain()

    def _on_goal(self, msg) -> None:
        try:
            goal = codec.decode_goal(msg)
            stamp = codec.time_to_stamp(msg.header.stamp)
        except codec.MessageError as e:
            self.get_logger().error(f"skipping malformed /goal_pose: {e}")
            return
        if self._goal is not None and stamp == self._book.goal_stamp and np.array_equal(goal, self._goal):
            return  # the same goal delivered again
        try:
            self.wg.reset(goal)
        except PlanningError as e:
            self.get_logger().error(f"skipping /goal_pose: {e}")
            return
        self._goal, self._book.goal_stamp = goal, stamp
        self._epoch += 1
        self._inflight = None
        if self._waiting is not None and self._waiting[0] < stamp:
            self._waiting = None  # a goal applies from its stamp on
        self._drain()

    def _on_event(self, msg) -> None:
        if '"episode_start"' not in msg.data and '"episode_end"' not in msg.data:
            return  # cheap filter: the others do not concern us
        try:
            ev = codec.decode_event(msg)
        except codec.MessageError as e:
            self.get_logger().error(f"skipping malformed event: {e}")
            return
        if ev["type"] == "episode_start":
            self._episode_starts.append((int(ev["stamp"]), int(ev["episode"])))
            self._episode_starts = self._episode_starts[-MAX_EPISODE_STARTS:]
            self._flush_events()
        elif ev["type"] == "episode_end":
            # The terminal observation (stamped like episode_end) awaits no command: the
            # headless loop never shows it to the waypoint step, so neither do we.
            self._terminal_stamps = ({int(ev["stamp"])} | self._terminal_stamps) if len(
                self._terminal_stamps) < MAX_EPISODE_STARTS else {int(ev["stamp"])}

    def _on_reset(self, request, response):
        if answer_not_ready(self, (self._event_pub, self._sub_pub, self._plan_pub), response):  # a replan published now could reach the evaluator after its episode's end
            return response
        self._epoch += 1
        self._inflight = None
        self._waiting = None
        self._goal = None  # wg.reset(goal) follows with the next /goal_pose
        self._book.reset()
        # The next episode's start event is stamped after every observation seen so far
        # (sim time continues across episodes), whether it came before this reset or after.
        self._episode_floor = self._book.newest
        if self._unsent_events:
            self.get_logger().error(f"dropping {len(self._unsent_events)} replan event(s): no episode_start "
                                    "event came for their episode")
            self._unsent_events = []
        response.success = True
        response.message = "waypoint generator reset"
        return response

    def _on_retry_timer(self) -> None:
        req = self._inflight
        if req is None:
            self._retry_timer.cancel()
            return
        now = self._wall.now().nanoseconds
        if req.future is None:
            if self._cli.service_is_ready():
                self._send(req)
        elif not req.future.done() and now - req.sent_at > self._retry_ns:
            self.get_logger().warn(f"GetPlan for {req.stamp} ns unanswered after {self._retry_ns / 1e9:.1f} s: "
                                   "sending it again")
            self._cli.remove_pending_request(req.future)
            self._send(req)

    # --- the step -------------------------------------------------------------------------
    def _drain(self) -> None:
        """Run the step for the waiting observation, if a goal is set and no plan is in flight."""
        if self._goal is None or self._inflight is not None or self._waiting is None:
            return
        stamp, pose = self._waiting
        self._waiting = None
        reason = self.wg.needs_plan(pose, stamp)
        if reason:
            self._inflight = _PlanRequest(stamp, pose, reason, self._epoch)
            self._retry_timer.reset()
            if self._cli.service_is_ready():
                self._send(self._inflight)
            else:
                self.get_logger().info(f"waiting for {GET_PLAN}", throttle_duration_sec=5.0)
            return
        self._answer(stamp, pose)

    def _send(self, req: _PlanRequest) -> None:
        request = GetPlan.Request(start=codec.encode_pose(req.pose, req.stamp),
                                  goal=codec.encode_goal(self._goal, req.stamp), tolerance=0.0)
        req.sent_at = self._wall.now().nanoseconds
        req.future = self._cli.call_async(request)
        req.future.add_done_callback(lambda fut, req=req: self._on_plan(req, fut))

    def _on_plan(self, req: _PlanRequest, fut: Future) -> None:
        if req is not self._inflight or req.future is not fut or req.epoch != self._epoch:
            return  # answered for a request that a reset, a new goal or a retry replaced
        self._inflight = None
        self._retry_timer.cancel()
        path = np.zeros((0, 2))
        try:
            path = codec.decode_path(fut.result().plan)[0]
        except codec.MessageError as e:
            self.get_logger().error(f"GetPlan answer for {req.stamp} ns is malformed: {e}")
        except Exception as e:  # the call itself failed
            self.get_logger().error(f"GetPlan for {req.stamp} ns failed: {e}")
        if len(path):
            self.wg.set_plan(path, req.stamp)
        else:
            # Unreachable for now (the planner logged why): keep the old plan, if any, and
            # ask again after t_lim, as the headless loop does.
            self.plan_failures += 1
            self.wg.plan_failed(req.stamp)
        if req.reason != "initial":
            self.replans += 1
            self._unsent_events.append(replan_event(-1, req.stamp, req.reason))
            self._flush_events()
        self._answer(req.stamp, req.pose)
        self._drain()

    def _answer(self, stamp: int, pose: np.ndarray) -> None:
        subgoal, local_plan = self.wg.update(pose, stamp)
        answer = (cdr.pose_bytes(np.asarray(subgoal, dtype=float)[:2], stamp), cdr.path_bytes(local_plan, stamp))
        self._publish(*answer)
        self.answered += 1
        self._book.answered(stamp, answer)

    def _publish(self, subgoal, local_plan) -> None:
        self._plan_pub.publish(local_plan)
        self._sub_pub.publish(subgoal)

    # --- replan events --------------------------------------------------------------------
    def _episode_at(self, stamp: int) -> int | None:
        """The episode of a replan at ``stamp``: the latest start in (episode floor, stamp]."""
        best = None
        for s, k in self._episode_starts:
            if self._episode_floor < s <= stamp and (best is None or s >= best[0]):
                best = (s, k)
        return None if best is None else best[1]

    def _flush_events(self) -> None:
        keep = []
        for ev in self._unsent_events:
            if ev["stamp"] in self._terminal_stamps:
                continue  # planned for a terminal observation that raced its episode_end
            k = self._episode_at(ev["stamp"])
            if k is None:
                keep.append(ev)
                continue
            ev["episode"] = k
            self._event_pub.publish(codec.encode_event(ev))
        self._unsent_events = keep


def main(argv: list[str] | None = None) -> int:
    return run_node(WaypointNode, argv)


if __name__ == "__main__":
    sys.exit(main())
