"""The waypoint node over DDS: answers /odom(t_k) with /subgoal(t_k) and /local_plan(t_k), GetPlan
through call_async, replan events with their episode, unreachable goals, duplicates and reset."""
from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("rclpy")

from nav_msgs.srv import GetPlan  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from arena_sim import codec  # noqa: E402
from arena_sim.node_toolkit import NOT_READY, unmatched_publishers  # noqa: E402
from arena_sim.types import Observation  # noqa: E402
from arena_waypoint.node import WaypointNode  # noqa: E402
from arena_waypoint.waypoint import WaypointGenerator, WaypointParams  # noqa: E402
from ros_nav_harness import Probe, RosHarness, wait_for  # noqa: E402

DT = 100_000_000
GOAL = np.array([9.0, 1.0])


@pytest.fixture(autouse=True)
def _ros_log(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))


class FakeGlobalPlanner(Node):
    """Answers GetPlan with ``reply(start_xy, goal_xy)`` (an (N, 2) path; empty = unreachable)."""

    def __init__(self, context):
        super().__init__("global_planner", context=context)
        self.requests = []
        self.reply = lambda s, g: np.vstack([s, g])
        self.create_service(GetPlan, "~/get_plan", self._serve)

    def _serve(self, request, response):
        start, stamp = codec.decode_pose(request.start)
        goal = codec.decode_goal(request.goal)
        self.requests.append((start, stamp, goal))
        response.plan = codec.encode_path(np.asarray(self.reply(start[:2], goal), float).reshape(-1, 2), stamp)
        return response


def odom(stamp: int, x: float, y: float, theta: float = 0.0):
    obs = Observation(stamp=stamp, pose=np.array([x, y, theta]), velocity=np.zeros(2),
                      scan=np.full(8, np.inf, np.float32), angle_min=0.0, angle_increment=0.7, range_max=3.5,
                      goal=GOAL)
    return codec.encode_odom(obs)


def episode_start(k: int, stamp: int) -> String:
    return codec.encode_event({"schema": codec.EVENT_SCHEMA, "type": "episode_start", "episode": k,
                               "scenario": "test", "seed": 1, "start": [1.0, 1.0, 0.0], "goal": GOAL.tolist(),
                               "stamp": stamp})


class Reference:
    """The same step order with the core alone, as the headless loop runs it."""

    def __init__(self, goal):
        self.wg = WaypointGenerator(WaypointParams.load())
        self.wg.reset(goal)

    def step(self, stamp, pose, plan_fn):
        pose = codec.decode_odom(odom(stamp, *pose))[0]
        reason = self.wg.needs_plan(pose, stamp)
        if reason:
            path = plan_fn(codec.roundtrip_pose(pose, stamp)[:2], GOAL)
            if len(path):
                self.wg.set_plan(codec.roundtrip_plan(path, stamp), stamp)
            else:
                self.wg.plan_failed(stamp)
        sub, lp = self.wg.update(pose, stamp)
        return reason, codec.roundtrip_pose(sub, stamp)[:2], codec.roundtrip_plan(lp, stamp)


@pytest.fixture
def graph():
    h = RosHarness()
    node = h.add(WaypointNode(context=h.context))
    planner = h.add(FakeGlobalPlanner(h.context))
    probe = h.add(Probe(h.context, listen=("/subgoal", "/local_plan", "/arena/events")))
    h.start()
    try:
        probe.wait_matched(("/odom", "/goal_pose", "/arena/events"))
        wait_for(lambda: node._cli.service_is_ready(), what="GetPlan matched")
        yield h, node, planner, probe
    finally:
        h.close()


def answers(probe):
    subs = [codec.decode_pose(m)[0][:2].tolist() + [codec.time_to_stamp(m.header.stamp)]
            for m in probe.received["/subgoal"]]
    plans = [codec.decode_path(m) for m in probe.received["/local_plan"]]
    return subs, plans


def replans(probe):
    evs = [json.loads(m.data) for m in probe.received["/arena/events"]]
    return [e for e in evs if e["type"] == "replan"]


def test_answers_each_odom_with_its_stamp_and_resends_duplicates(graph):
    h, node, planner, probe = graph
    ref = Reference(GOAL)
    probe.pub("/arena/events", episode_start(0, 10 * DT))
    probe.pub("/odom", odom(10 * DT, 1.0, 1.0))  # before the goal: buffered
    probe.pub("/goal_pose", codec.encode_goal(GOAL, 10 * DT))
    wait_for(lambda: len(probe.received["/subgoal"]) == 1, what="subgoal(t_0)")
    wait_for(lambda: len(probe.received["/local_plan"]) == 1, what="local_plan(t_0)")
    start, stamp, goal = planner.requests[0]
    assert stamp == 10 * DT and start[:2].tolist() == [1.0, 1.0] and goal.tolist() == GOAL.tolist()
    reason, sub, lp = ref.step(10 * DT, (1.0, 1.0), planner.reply)
    assert reason == "initial"
    subs, plans = answers(probe)
    assert subs[0] == sub.tolist() + [10 * DT]
    np.testing.assert_array_equal(plans[0][0], lp)
    assert plans[0][1] == 10 * DT

    # Next step on course: answered without a new plan.
    probe.pub("/odom", odom(11 * DT, 1.03, 1.0))
    wait_for(lambda: len(probe.received["/subgoal"]) == 2, what="subgoal(t_1)")
    _, sub1, lp1 = ref.step(11 * DT, (1.03, 1.0), planner.reply)
    wait_for(lambda: len(probe.received["/local_plan"]) == 2, what="local_plan(t_1)")
    subs, plans = answers(probe)
    assert subs[1] == sub1.tolist() + [11 * DT]
    np.testing.assert_array_equal(plans[1][0], lp1)
    assert len(planner.requests) == 1

    # A duplicate /odom(t_1): the same answer again, no new computation.
    probe.pub("/odom", odom(11 * DT, 1.03, 1.0))
    wait_for(lambda: len(probe.received["/local_plan"]) == 3 and len(probe.received["/subgoal"]) == 3,
             what="re-sent answer")
    subs, plans = answers(probe)
    assert subs[2] == subs[1]
    np.testing.assert_array_equal(plans[2][0], plans[1][0])
    assert node.answered == 2 and node.resent == 1
    assert replans(probe) == []  # the initial plan is no replan


def test_replan_event_carries_reason_episode_and_stamp(graph):
    h, node, planner, probe = graph
    ref = Reference(GOAL)
    probe.pub("/goal_pose", codec.encode_goal(GOAL, 20 * DT))
    probe.pub("/odom", odom(20 * DT, 1.0, 1.0))
    wait_for(lambda: len(probe.received["/subgoal"]) == 1, what="first answer")
    ref.step(20 * DT, (1.0, 1.0), planner.reply)
    # Far off the path: the episode_start has not come yet, so the replan event waits for it.
    probe.pub("/odom", odom(21 * DT, 3.0, 3.5))
    wait_for(lambda: len(probe.received["/subgoal"]) == 2, what="answer after the replan")
    reason, sub, _ = ref.step(21 * DT, (3.0, 3.5), planner.reply)
    assert reason in ("no_intersection", "off_course")
    assert len(planner.requests) == 2 and planner.requests[1][1] == 21 * DT
    assert answers(probe)[0][1] == sub.tolist() + [21 * DT]
    assert replans(probe) == [] and node.replans == 1
    probe.pub("/arena/events", episode_start(7, 20 * DT))
    wait_for(lambda: len(replans(probe)) == 1, what="the replan event")
    ev = replans(probe)[0]
    assert (ev["episode"], ev["stamp"], ev["reason"]) == (7, 21 * DT, reason)
    codec.validate_event(ev)


def test_unreachable_goal_answers_goal_and_straight_local_plan(graph):
    h, node, planner, probe = graph
    planner.reply = lambda s, g: np.zeros((0, 2))
    probe.pub("/goal_pose", codec.encode_goal(GOAL, 5 * DT))
    probe.pub("/odom", odom(5 * DT, 2.0, 1.5))
    wait_for(lambda: len(probe.received["/local_plan"]) == 1 and len(probe.received["/subgoal"]) == 1,
             what="fallback answer")
    subs, plans = answers(probe)
    assert subs[0] == GOAL.tolist() + [5 * DT]
    np.testing.assert_array_equal(plans[0][0], [[2.0, 1.5], GOAL])
    assert node.plan_failures == 1
    # Without a plan it heads for the goal and asks again only after t_lim (4 s), still
    # "initial": no replan event.
    probe.pub("/odom", odom(6 * DT, 2.0, 1.5))
    wait_for(lambda: len(probe.received["/subgoal"]) == 2, what="answer without a request")
    assert len(planner.requests) == 1
    probe.pub("/odom", odom(45 * DT, 2.0, 1.5))
    wait_for(lambda: len(planner.requests) == 2, what="the retry after t_lim")
    wait_for(lambda: len(probe.received["/subgoal"]) == 3, what="third answer")
    assert replans(probe) == []


def test_reset_forgets_the_goal_and_buffers_until_the_next(graph):
    h, node, planner, probe = graph
    probe.pub("/goal_pose", codec.encode_goal(GOAL, 5 * DT))
    probe.pub("/odom", odom(5 * DT, 1.0, 1.0))
    wait_for(lambda: len(probe.received["/subgoal"]) == 1, what="first answer")
    assert probe.call(Trigger, "/waypoint_generator/reset", Trigger.Request()).success
    probe.pub("/odom", odom(5 * DT, 1.0, 1.0))  # a late duplicate of the old episode: stale now
    probe.pub("/odom", odom(6 * DT, 4.0, 2.0))
    wait_for(lambda: node._waiting is not None, what="the new step waiting")
    assert len(probe.received["/subgoal"]) == 1 and len(planner.requests) == 1
    new_goal = np.array([1.0, 4.0])
    probe.pub("/goal_pose", codec.encode_goal(new_goal, 6 * DT))
    wait_for(lambda: len(probe.received["/subgoal"]) == 2, what="answer in the new episode")
    start, stamp, goal = planner.requests[1]
    assert stamp == 6 * DT and start[:2].tolist() == [4.0, 2.0] and goal.tolist() == new_goal.tolist()
    assert answers(probe)[0][1][2] == 6 * DT


def test_reset_answers_not_ready_while_a_listed_subscription_is_unmatched(graph, monkeypatch):
    """Its events must reach every subscriber from the first episode on: until the evaluator
    (here the probe) is matched, the reset says so and changes nothing."""
    h, node, planner, probe = graph
    assert unmatched_publishers(node, (node._event_pub, node._sub_pub, node._plan_pub)) == []
    epoch = node._epoch
    monkeypatch.setattr(node._event_pub, "get_subscription_count", lambda: 0)
    answer = probe.call(Trigger, "/waypoint_generator/reset", Trigger.Request())
    assert not answer.success and answer.message.startswith(NOT_READY)
    assert "/arena/events: 0 of 2 subscriptions matched" in answer.message  # the probe's and its own
    assert node._epoch == epoch
    monkeypatch.undo()
    assert probe.call(Trigger, "/waypoint_generator/reset", Trigger.Request()).success and node._epoch == epoch + 1


def test_a_subscription_that_can_never_match_does_not_hold_the_reset(graph):
    """A viewer asking /subgoal for transient_local, which the waypoint does not offer, is listed
    in the graph but never matched: it must not keep the suite from starting."""
    h, node, planner, probe = graph
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.create_subscription(codec.TOPICS["/subgoal"].msg_type, "/subgoal", lambda m: None, qos)
    wait_for(lambda: len(node.get_subscriptions_info_by_topic("/subgoal")) == 2, what="the viewer in the graph")
    assert unmatched_publishers(node, (node._sub_pub,)) == []
    assert probe.call(Trigger, "/waypoint_generator/reset", Trigger.Request()).success


def test_malformed_odom_is_skipped(graph):
    h, node, planner, probe = graph
    probe.pub("/goal_pose", codec.encode_goal(GOAL, 5 * DT))
    bad = odom(5 * DT, 1.0, 1.0)
    bad.pose.pose.orientation.w = 0.0  # zero quaternion
    probe.pub("/odom", bad)
    probe.pub("/odom", odom(6 * DT, 1.0, 1.0))
    wait_for(lambda: len(probe.received["/subgoal"]) == 1, what="the good odom answered")
    assert codec.time_to_stamp(probe.received["/subgoal"][0].header.stamp) == 6 * DT


def test_terminal_observation_after_episode_end_gets_no_answer(graph):
    h, node, planner, probe = graph
    probe.pub("/goal_pose", codec.encode_goal(GOAL, 5 * DT))
    probe.pub("/odom", odom(5 * DT, 1.0, 1.0))
    wait_for(lambda: len(probe.received["/subgoal"]) == 1, what="first answer")
    probe.pub("/arena/events", codec.encode_event({
        "schema": codec.EVENT_SCHEMA, "type": "episode_end", "episode": 0, "stamp": 6 * DT, "reason": "timeout",
        "time_s": 0.1, "path_m": 0.0, "collisions": 0, "trajectory": [[0.0, 1.0, 1.0, 0.0]]}))
    wait_for(lambda: 6 * DT in node._terminal_stamps, what="episode_end seen")
    probe.pub("/odom", odom(6 * DT, 4.0, 4.0))  # the terminal observation, far off course
    probe.pub("/odom", odom(7 * DT, 1.0, 1.0))  # (a later stamp still gets its answer)
    wait_for(lambda: len(probe.received["/subgoal"]) == 2, what="the next stamp's answer")
    assert codec.time_to_stamp(probe.received["/subgoal"][1].header.stamp) == 7 * DT
    assert len(planner.requests) == 1 and replans(probe) == []


@pytest.mark.parametrize("override, needle", [
    (("d_ahead", -1.0), r"with -p d_ahead: key 'd_ahead' = -1.0 out of range"),
    (("mode", "nearest"), "key 'mode' = 'nearest' must be one of spatial_horizon, subsample"),
    (("bogus", 2), "unknown key 'bogus'"),
    (("plan_retry_s", "soon"), "key 'plan_retry_s' = 'soon' must be of type float"),
])
def test_bad_parameters_fail_at_start_naming_key_and_source(override, needle):
    from rclpy.parameter import Parameter

    from arena_sim.errors import ConfigError
    h = RosHarness()
    try:
        with pytest.raises(ConfigError, match=needle):
            WaypointNode(context=h.context, parameter_overrides=[Parameter(override[0], value=override[1])])
    finally:
        h.close()
