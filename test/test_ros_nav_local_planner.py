"""The generic local-planner node over DDS: exact-stamp sync, one answer per stamp, duplicates, reset."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from arena_planners.base import available, make_planner  # noqa: E402
from arena_planners.node import LocalPlannerNode  # noqa: E402
from arena_sim import codec  # noqa: E402
from arena_sim.errors import ConfigError  # noqa: E402
from arena_sim.params import PARAMS_DIR  # noqa: E402
from arena_sim.types import Observation  # noqa: E402
from ros_nav_harness import Probe, RosHarness, wait_for  # noqa: E402

DT = 100_000_000
INPUTS = ("/odom", "/scan", "/subgoal", "/local_plan", "/goal_pose")


@pytest.fixture(autouse=True)
def _ros_log(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))


def observation(stamp: int, x: float = 1.0, wall_x: float | None = None) -> Observation:
    """The robot at (x, 1) facing +x, goal at (6, 1), optionally a wall ahead at ``wall_x``."""
    n = 360
    ang = -np.pi + 2 * np.pi / n * np.arange(n)
    scan = np.full(n, np.inf, dtype=np.float32)
    if wall_x is not None:
        c = np.cos(ang)
        with np.errstate(divide="ignore"):
            r = np.where(c > 1e-6, (wall_x - x) / c, np.inf)
        scan = np.where(r <= 3.5, r, np.inf).astype(np.float32)
    goal = np.array([6.0, 1.0])
    return Observation(stamp=stamp, pose=np.array([x, 1.0, 0.0]), velocity=np.array([0.1, 0.0]), scan=scan,
                       angle_min=-np.pi, angle_increment=2 * np.pi / n, range_max=3.5, goal=goal,
                       subgoal=np.array([x + 1.55, 1.0]), local_plan=np.array([[x, 1.0], [x + 1.55, 1.0]]))


def publish_step(probe: Probe, obs: Observation, parts=("/odom", "/scan", "/subgoal", "/local_plan")) -> None:
    msgs = {"/odom": codec.encode_odom(obs), "/scan": codec.encode_scan(obs),
            "/subgoal": codec.encode_subgoal(obs.subgoal, obs.stamp),
            "/local_plan": codec.encode_path(obs.local_plan, obs.stamp)}
    for topic in parts:
        probe.pub(topic, msgs[topic])


@pytest.fixture
def graph():
    h = RosHarness()
    node = h.add(LocalPlannerNode(context=h.context,
                                  parameter_overrides=[Parameter("planner", value="dwa")]))
    probe = h.add(Probe(h.context, listen=("/cmd_vel",)))
    h.start()
    try:
        probe.wait_matched(INPUTS)
        yield h, node, probe
    finally:
        h.close()


def cmds(probe):
    return [codec.decode_command(m) for m in probe.received["/cmd_vel"]]


def test_answers_once_per_stamp_with_the_planners_command(graph):
    h, node, probe = graph
    obs0 = observation(5 * DT)
    probe.pub("/goal_pose", codec.encode_goal(obs0.goal, obs0.stamp))
    # Parts of one step in any order; nothing goes out before the set is complete.
    publish_step(probe, obs0, ("/subgoal", "/scan", "/local_plan"))
    publish_step(probe, obs0, ("/odom",))
    wait_for(lambda: len(probe.received["/cmd_vel"]) == 1, what="the command for t_0")
    v, w, stamp = cmds(probe)[0]
    assert stamp == obs0.stamp
    # The same command the planner computes from the observation as the codec delivers it.
    expected = make_planner("dwa").compute(codec.roundtrip_observation(obs0))
    assert (v, w) == pytest.approx(expected, abs=0, rel=0)

    # A duplicate step (the simulator re-sending t_0): the cached command, not a new computation.
    publish_step(probe, obs0)
    wait_for(lambda: len(probe.received["/cmd_vel"]) == 2, what="the re-sent command")
    assert cmds(probe)[1] == cmds(probe)[0]
    assert node.answered == 1 and node.resent == 1

    # The next stamp is answered with its own stamp.
    obs1 = observation(6 * DT, x=1.03, wall_x=2.0)
    publish_step(probe, obs1)
    wait_for(lambda: len(probe.received["/cmd_vel"]) == 3, what="the command for t_1")
    assert cmds(probe)[2][2] == obs1.stamp
    assert node.answered == 2


def test_waits_for_the_goal_and_an_incomplete_stamp_gets_no_answer(graph):
    h, node, probe = graph
    obs0 = observation(3 * DT)
    publish_step(probe, obs0)  # no goal yet: buffered
    obs1 = observation(4 * DT)
    publish_step(probe, obs1, ("/odom", "/scan", "/subgoal"))  # /local_plan missing
    wait_for(lambda: len(node._pending) == 2, what="both stamps buffered")
    assert probe.received["/cmd_vel"] == []
    probe.pub("/goal_pose", codec.encode_goal(obs0.goal, obs0.stamp))
    wait_for(lambda: len(probe.received["/cmd_vel"]) == 1, what="the buffered step's answer")
    assert cmds(probe)[0][2] == obs0.stamp
    publish_step(probe, obs1, ("/local_plan",))
    wait_for(lambda: len(probe.received["/cmd_vel"]) == 2, what="t_1 once complete")
    assert [c[2] for c in cmds(probe)] == [obs0.stamp, obs1.stamp]


def test_reset_forgets_goal_and_drops_the_old_episodes_stamps(graph):
    h, node, probe = graph
    obs0 = observation(2 * DT)
    probe.pub("/goal_pose", codec.encode_goal(obs0.goal, obs0.stamp))
    publish_step(probe, obs0)
    wait_for(lambda: len(probe.received["/cmd_vel"]) == 1, what="the first answer")
    res = probe.call(Trigger, "/local_planner/reset", Trigger.Request())
    assert res.success
    # A late message of the old episode is stale; a new-episode step waits for the new goal.
    obs_new = observation(3 * DT, x=2.0)
    publish_step(probe, obs0)
    publish_step(probe, obs_new)
    wait_for(lambda: len(node._pending) == 1, what="the new step buffered")
    assert len(probe.received["/cmd_vel"]) == 1  # no re-send after a reset: the cache is gone
    probe.pub("/goal_pose", codec.encode_goal(obs_new.goal, obs_new.stamp))
    wait_for(lambda: len(probe.received["/cmd_vel"]) == 2, what="the new episode's first answer")
    assert cmds(probe)[1][2] == obs_new.stamp


def test_malformed_message_is_logged_and_skipped(graph):
    h, node, probe = graph
    obs0 = observation(2 * DT)
    probe.pub("/goal_pose", codec.encode_goal(obs0.goal, obs0.stamp))
    bad = codec.encode_odom(obs0)
    bad.header.frame_id = "odom"  # poses must be in map
    probe.pub("/odom", bad)
    publish_step(probe, obs0, ("/scan", "/subgoal", "/local_plan"))
    wait_for(lambda: node.dropped >= 1, what="the bad odom rejected")
    assert probe.received["/cmd_vel"] == []
    publish_step(probe, obs0, ("/odom",))
    wait_for(lambda: len(probe.received["/cmd_vel"]) == 1, what="the answer once a good odom came")


@pytest.mark.parametrize("overrides, needle", [
    ([Parameter("planner", value="nonexistent")], "unknown planner 'nonexistent'"),
    ([Parameter("planner", value="dwa"), Parameter("v_samples", value=1)], "v_samples"),
    ([Parameter("planner", value="dwa"), Parameter("no_such_key", value=1.0)], "unknown key 'no_such_key'"),
    ([Parameter("planner", value=3)], "key 'planner' = 3 must be of type str"),
])
def test_bad_parameters_fail_with_one_line(overrides, needle):
    h = RosHarness()
    try:
        with pytest.raises(ConfigError, match=needle.replace("(", r"\(")):
            LocalPlannerNode(context=h.context, parameter_overrides=overrides)
    finally:
        h.close()


def test_real_time_a_newer_answered_stamp_makes_older_incomplete_ones_moot(graph):
    """In real time the simulator applies the latest command: once t_2 is answered, a late
    completion of t_1 gets no (older) command."""
    h, node, probe = graph
    obs1, obs2 = observation(7 * DT), observation(8 * DT, x=1.03)
    probe.pub("/goal_pose", codec.encode_goal(obs1.goal, obs1.stamp))
    publish_step(probe, obs1, ("/odom", "/scan", "/subgoal"))
    wait_for(lambda: len(node._pending) == 1, what="t_1 pending")
    publish_step(probe, obs2)
    wait_for(lambda: len(probe.received["/cmd_vel"]) == 1, what="t_2 answered")
    publish_step(probe, obs1, ("/local_plan",))
    wait_for(lambda: node.dropped >= 1, what="the late part dropped")
    assert [c[2] for c in cmds(probe)] == [obs2.stamp] and node.answered == 1


SHIPPED = sorted(p.stem for p in PARAMS_DIR.glob("*.yaml") if p.stem in available())


@pytest.mark.parametrize("name", SHIPPED)
def test_hosts_each_shipped_planner_with_the_parameters_headless_mode_reads(name):
    """``--params-file params/<name>.yaml`` (as the launcher starts it): the hosted planner and
    its validated parameters equal ``make_planner(name)``'s, so both modes run the same planner."""
    h = RosHarness()
    try:
        node = LocalPlannerNode(context=h.context,
                                cli_args=["--ros-args", "--params-file", str(PARAMS_DIR / f"{name}.yaml")])
        ref = make_planner(name)
        assert type(node.planner) is type(ref) and node.planner.params == ref.params
        node.destroy_node()
    finally:
        h.close()


def test_a_planner_that_needs_obstacles_waits_for_them(tmp_path):
    """A registered third-party planner declaring ``needs_obstacles`` also gets /obstacles(t_k)."""
    from arena_planners.base import LocalPlanner, register

    @register("test_needs_obstacles")
    class CountObstacles(LocalPlanner):
        needs_obstacles = True

        def compute(self, obs):
            return 0.01 * len(obs.obstacles), float(obs.obstacles[:, 4].sum())

    h = RosHarness()
    node = h.add(LocalPlannerNode(context=h.context,
                                  parameter_overrides=[Parameter("planner", value="test_needs_obstacles")]))
    probe = h.add(Probe(h.context, listen=("/cmd_vel",)))
    h.start()
    try:
        probe.wait_matched(INPUTS + ("/obstacles",))
        obs = observation(4 * DT)
        probe.pub("/goal_pose", codec.encode_goal(obs.goal, obs.stamp))
        publish_step(probe, obs)
        wait_for(lambda: len(node._pending) == 1 and len(node._pending[obs.stamp]) == 4, what="step buffered")
        assert probe.received["/cmd_vel"] == []
        probe.pub("/obstacles", codec.encode_obstacles(np.array([[2.0, 1.0, 0.1, 0.0, 0.25],
                                                                 [3.0, 2.0, 0.0, 0.1, 0.5]]), obs.stamp))
        wait_for(lambda: len(probe.received["/cmd_vel"]) == 1, what="the answer with obstacles")
        assert cmds(probe)[0] == (pytest.approx(0.02), pytest.approx(0.75), obs.stamp)
    finally:
        h.close()
        from arena_planners import base
        base._REGISTRY.pop("test_needs_obstacles", None)  # keep the registry as other tests expect it
