"""The global-planner node over DDS: GetPlan with the scan of the start's stamp, unreachable goals."""
from __future__ import annotations

import threading

import numpy as np
import pytest

pytest.importorskip("rclpy")

from nav_msgs.srv import GetPlan  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from arena_planners.astar import AStarParams, AStarPlanner  # noqa: E402
from arena_planners.global_planner_node import GlobalPlannerNode  # noqa: E402
from arena_sim import codec  # noqa: E402
from arena_sim.errors import ConfigError  # noqa: E402
from arena_sim.types import Observation, RobotParams  # noqa: E402
from arena_sim.world import World  # noqa: E402
from ros_nav_harness import Probe, RosHarness, wait_for  # noqa: E402

DT = 100_000_000


@pytest.fixture(autouse=True)
def _ros_log(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))


def small_world() -> World:
    """10 m x 6 m at 0.1 m/cell, walled; a closed 1 m box around (8.5, 4.5)."""
    occ = np.zeros((60, 100), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[38:53, 78:93] = True
    occ[40:51, 80:91] = False  # hollow inside: free but unreachable
    return World(occupied=occ, resolution=0.1, origin=(0.0, 0.0), name="small")


def scan_obs(stamp: int, pose, blocker_x: float | None) -> Observation:
    """A 360-beam scan from ``pose`` seeing a 1.2 m wide wall segment at x = blocker_x (map frame)."""
    n = 360
    ang = -np.pi + 2 * np.pi / n * np.arange(n) + pose[2]
    r = np.full(n, np.inf)
    if blocker_x is not None:
        c, s = np.cos(ang), np.sin(ang)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (blocker_x - pose[0]) / c
        y = pose[1] + t * s
        hit = (c > 1e-6) & (np.abs(y - pose[1]) <= 0.6) & (t <= 3.5)
        r[hit] = t[hit]
    return Observation(stamp=stamp, pose=np.asarray(pose, float), velocity=np.zeros(2), scan=r.astype(np.float32),
                       angle_min=-np.pi, angle_increment=2 * np.pi / n, range_max=3.5, goal=np.zeros(2))


def request(start, goal, stamp: int) -> GetPlan.Request:
    return GetPlan.Request(start=codec.encode_pose(start, stamp), goal=codec.encode_goal(goal, stamp), tolerance=0.0)


def direct_plan(world, start, goal, obs=None):
    """What the headless loop computes for the same request (codec round trips included)."""
    planner = AStarPlanner(RobotParams.load(), AStarParams.load())
    pts = None
    if obs is not None:
        rt = codec.roundtrip_observation(obs.replace(goal=np.asarray(goal, float)))
        pts = rt.replace(pose=codec.roundtrip_pose(start, obs.stamp)).scan_points()
    return codec.roundtrip_plan(planner.plan(world, np.asarray(start[:2], float), np.asarray(goal, float), pts))


@pytest.fixture
def graph():
    h = RosHarness()
    node = h.add(GlobalPlannerNode(context=h.context, parameter_overrides=[Parameter("scan_wait_s", value=0.3)]))
    probe = h.add(Probe(h.context, listen=("/plan",)))
    h.start()
    try:
        probe.wait_matched(("/map", "/scan"))
        world = small_world()
        probe.pub("/map", codec.encode_map(world))
        wait_for(lambda: node.world is not None, what="the map")
        yield h, node, probe, world
    finally:
        h.close()


def call_async(probe, req):
    """Call GetPlan from a helper thread; returns (thread, result box)."""
    box = {}
    t = threading.Thread(target=lambda: box.setdefault("res", probe.call(GetPlan, "/global_planner/get_plan", req)))
    t.start()
    return t, box


def test_no_scan_at_all_plans_on_the_map_after_the_wall_clock_limit(graph):
    h, node, probe, world = graph
    start, goal = (1.0, 3.0, 0.0), (7.0, 1.0)
    res = probe.call(GetPlan, "/global_planner/get_plan", request(start, goal, 3 * DT))
    np.testing.assert_array_equal(codec.decode_path(res.plan)[0], direct_plan(world, start, goal, None))
    assert node.scanless == 1 and node.plans == 1


def test_plan_routes_around_the_scan_hits_and_is_published(graph):
    h, node, probe, world = graph
    start, goal = (1.0, 3.0, 0.0), (7.0, 3.0)
    obs = scan_obs(7 * DT, start, blocker_x=2.5)
    probe.pub("/scan", codec.encode_scan(obs))
    wait_for(lambda: 7 * DT in node._scans, what="scan(t) buffered")
    res = probe.call(GetPlan, "/global_planner/get_plan", request(start, goal, 7 * DT))
    path, stamp = codec.decode_path(res.plan)
    assert stamp == 7 * DT
    np.testing.assert_array_equal(path, direct_plan(world, start, goal, obs))
    # The blocker at x = 2.5 spans y in [2.4, 3.6]: the path leaves the straight line there.
    near = path[np.abs(path[:, 0] - 2.5) < 0.3]
    assert near.size == 0 or np.all(np.abs(near[:, 1] - 3.0) > 0.6)
    assert not np.array_equal(path, direct_plan(world, start, goal, None))
    wait_for(lambda: len(probe.received["/plan"]) >= 1, what="/plan")
    np.testing.assert_array_equal(codec.decode_path(probe.received["/plan"][-1])[0], path)


def test_request_before_its_scan_waits_for_it(graph):
    h, node, probe, world = graph
    start, goal = (1.0, 3.0, 0.0), (7.0, 3.0)
    t, box = call_async(probe, request(start, goal, 9 * DT))
    wait_for(lambda: 9 * DT in node._scan_waiters, what="the request waiting for scan(t)")
    obs = scan_obs(9 * DT, start, blocker_x=2.5)
    probe.pub("/scan", codec.encode_scan(obs))
    t.join(timeout=15)
    path, _ = codec.decode_path(box["res"].plan)
    np.testing.assert_array_equal(path, direct_plan(world, start, goal, obs))
    assert node.scanless == 0


def test_scan_that_will_never_come_plans_on_the_map(graph):
    h, node, probe, world = graph
    start, goal = (1.0, 3.0, 0.0), (7.0, 3.0)
    t, box = call_async(probe, request(start, goal, 4 * DT))
    wait_for(lambda: 4 * DT in node._scan_waiters, what="the request waiting")
    probe.pub("/scan", codec.encode_scan(scan_obs(5 * DT, start, blocker_x=2.5)))  # newer: 4 is lost
    t.join(timeout=15)
    path, _ = codec.decode_path(box["res"].plan)
    np.testing.assert_array_equal(path, direct_plan(world, start, goal, None))
    assert node.scanless == 1


def test_unreachable_goal_gives_an_empty_plan_and_the_node_keeps_serving(graph):
    h, node, probe, world = graph
    probe.pub("/scan", codec.encode_scan(scan_obs(2 * DT, (1.0, 3.0, 0.0), None)))
    wait_for(lambda: 2 * DT in node._scans, what="scan")
    res = probe.call(GetPlan, "/global_planner/get_plan", request((1.0, 3.0, 0.0), (8.5, 4.5), 2 * DT))
    assert len(res.plan.poses) == 0 and res.plan.header.frame_id == "map"
    assert node.failures == 1
    res = probe.call(GetPlan, "/global_planner/get_plan", request((1.0, 3.0, 0.0), (7.0, 1.0), 2 * DT))
    assert len(res.plan.poses) >= 2
    bad = request((1.0, 3.0, 0.0), (7.0, 1.0), 2 * DT)
    bad.start.header.frame_id = "odom"
    res = probe.call(GetPlan, "/global_planner/get_plan", bad)
    assert len(res.plan.poses) == 0 and node.failures == 2


def test_bad_parameter_fails_at_start():
    h = RosHarness()
    try:
        with pytest.raises(ConfigError, match="inflation_margin"):
            GlobalPlannerNode(context=h.context, parameter_overrides=[Parameter("inflation_margin", value=-3.0)])
    finally:
        h.close()
