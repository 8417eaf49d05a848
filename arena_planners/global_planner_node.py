"""The global-planner node ``global_planner``: A* on /map (+ the scan's obstacle layer) as a service.

    python -m arena_planners.global_planner_node --ros-args \
        --params-file params/global_planner.yaml -p use_sim_time:=true

- /map (OccupancyGrid, reliable + transient_local, depth 1): the static world; requests that
  come before it wait for it.
- /scan (LaserScan): the recent scans, kept by stamp (``scan_buffer`` of them).
- /global_planner/get_plan (nav_msgs/srv/GetPlan): plans from ``request.start`` (a pose in
  ``map``, stamped t_k) to ``request.goal``, marking the hits of scan(t_k) (the scan whose
  stamp equals the start's) into the grid, as the headless loop does. When scan(t_k) has
  not arrived yet the request waits for it without blocking the node (an async service
  callback); when a newer scan shows it never will, or after ``scan_wait_s`` of wall time,
  it plans on the map alone and logs a warning. An unreachable goal gives an empty plan and
  a logged report (``failures`` counts them); the node never dies of a request.
- /plan (nav_msgs/Path, transient_local): every plan found, for viewers.
- /global_planner/reset (std_srvs/Trigger): forgets the scans.

A* parameters (``AStarParams``) come from params/global_planner.yaml (or the
``--params-file`` holding a ``global_planner`` section) with the node's parameters on top;
node-only keys: ``robot_params`` (path), ``scan_buffer``, ``scan_wait_s``.
"""
from __future__ import annotations

import sys
from collections import OrderedDict

import numpy as np
from nav_msgs.srv import GetPlan
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from std_srvs.srv import Trigger

from arena_planners.astar import PARAMS_FILE, PARAMS_NODE, AStarParams, AStarPlanner
from arena_sim import cdr, codec
from arena_sim.errors import PlanningError
from arena_sim.node_toolkit import (answer_not_ready, core_parameters, core_source, errors_named, node_parameter,
                                    node_params_file, params_source, run_node, step_subscription)
from arena_sim.params import load_params
from arena_sim.types import ROBOT_PARAMS_FILE, Observation, RobotParams

NODE_NAME = PARAMS_NODE  # "global_planner"


NODE_KEYS = ("robot_params", "scan_buffer", "scan_wait_s")


def read_parameters(node, cli_args=None) -> tuple[RobotParams, int, float, AStarParams]:
    """(robot, scan_buffer, scan_wait_s, A* parameters) from a node's parameters, validated;
    ``node`` is the node or a ``FileParameters`` (bringup checks the files before any node starts)."""
    source = params_source(NODE_NAME, cli_args)
    robot = RobotParams.load(node_parameter(node, "robot_params", str(ROBOT_PARAMS_FILE), source))
    buffer_size = node_parameter(node, "scan_buffer", 32, source)
    scan_wait_s = node_parameter(node, "scan_wait_s", 5.0, source)
    path = node_params_file(NODE_NAME, PARAMS_FILE, cli_args)
    overrides = core_parameters(node, NODE_KEYS)
    with errors_named(path, core_source(path, NODE_NAME, overrides)):
        return robot, buffer_size, scan_wait_s, load_params(AStarParams, path, NODE_NAME, overrides)


class GlobalPlannerNode(Node):
    """Serves GetPlan with ``AStarPlanner`` (see module docstring).

    ``plans`` counts answered requests with a path, ``failures`` those answered with an empty
    plan, ``scanless`` plans made without their scan.
    """

    def __init__(self, **node_kwargs):
        node_kwargs.setdefault("automatically_declare_parameters_from_overrides", True)
        super().__init__(NODE_NAME, **node_kwargs)
        robot, buffer_size, self._scan_wait_s, params = read_parameters(self, node_kwargs.get("cli_args"))
        self._buffer_size = max(1, buffer_size)
        self.planner = AStarPlanner(robot, params)

        self.world = None
        self._map_waiters: list[Future] = []
        self._scans: OrderedDict[int, object] = OrderedDict()  # stamp -> LaserScan
        self._newest_scan = -1
        self._scan_waiters: dict[int, list[Future]] = {}
        self.plans = self.failures = self.scanless = 0
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)  # lockstep stalls sim time, not this

        self.create_subscription(codec.TOPICS["/map"].msg_type, "/map", self._on_map, codec.qos_for("/map"))
        step_subscription(self, "/scan", self._on_scan, raw=True)  # kept as bytes, read when a plan uses it
        self._plan_pub = self.create_publisher(codec.TOPICS["/plan"].msg_type, "/plan", codec.qos_for("/plan"))
        # Reentrant: a request awaiting its scan must not keep the next request (or the scan
        # subscription, in the default group) from running.
        self.create_service(GetPlan, "~/get_plan", self._on_get_plan, callback_group=ReentrantCallbackGroup())
        self.create_service(Trigger, "~/reset", self._on_reset)

    # --- inputs ---------------------------------------------------------------------------
    def _on_map(self, msg) -> None:
        try:
            self.world = codec.decode_map(msg)
        except codec.MessageError as e:
            self.get_logger().error(f"skipping malformed /map: {e}")
            return
        h, w = self.world.shape
        self._warm_up()
        self.get_logger().info(f"map {w} x {h} cells at {self.world.resolution} m")
        for f in self._map_waiters:
            f.set_result(self.world)
        self._map_waiters.clear()

    def _warm_up(self) -> None:
        """Inflate the map and load the compiled search once now, so the first GetPlan of a
        lockstep run does not wait for it (the inflated grid is cached per world)."""
        free = np.argwhere(~self.planner.blocked_grid(self.world).astype(bool))
        if len(free):
            xy = self.world.cell_to_world(free[len(free) // 2][::-1])
            try:
                self.planner.plan(self.world, xy, xy)
            except PlanningError:
                pass

    def _on_scan(self, msg) -> None:
        # Only the stamp now: a scan is decoded (and checked) when a plan uses it.
        try:
            stamp = cdr.stamp_of(msg, "LaserScan")
        except codec.MessageError as e:
            self.get_logger().error(f"skipping malformed /scan: {e}")
            return
        self._scans[stamp] = msg
        self._scans.move_to_end(stamp)
        while len(self._scans) > self._buffer_size:
            self._scans.popitem(last=False)
        self._newest_scan = max(self._newest_scan, stamp)
        for s in [s for s in self._scan_waiters if s <= stamp]:
            # Equal: here it is. Older: topics keep order, so that scan will never come.
            for f in self._scan_waiters.pop(s):
                if not f.done():
                    f.set_result(msg if s == stamp else None)

    def _on_reset(self, request, response):
        if answer_not_ready(self, (self._plan_pub,), response):  # a recorder listed on /plan would miss the episode's first plan
            return response
        self._scans.clear()
        self._newest_scan = -1
        for waiters in self._scan_waiters.values():
            for f in waiters:
                if not f.done():
                    f.set_result(None)
        self._scan_waiters.clear()
        response.success = True
        response.message = "global planner reset" + ("" if self.world is not None else " (no map yet)")
        return response

    # --- the service ----------------------------------------------------------------------
    async def _scan_at(self, stamp: int):
        """scan(stamp), awaited if it has not come yet; None if it never will."""
        if stamp in self._scans:
            return self._scans[stamp]
        if stamp < self._newest_scan:
            return None
        fut = Future()
        self._scan_waiters.setdefault(stamp, []).append(fut)
        timer = None

        def give_up():
            timer.cancel()
            if not fut.done():
                fut.set_result(None)
        timer = self.create_timer(self._scan_wait_s, give_up, clock=self._wall)
        try:
            return await fut
        finally:
            self.destroy_timer(timer)

    async def _on_get_plan(self, request, response):
        try:
            start, stamp = codec.decode_pose(request.start, "GetPlan start")
            goal = codec.decode_goal(request.goal)
        except codec.MessageError as e:
            self.get_logger().error(f"GetPlan: malformed request: {e}")
            self.failures += 1
            response.plan = codec.encode_path(np.zeros((0, 2)), 0)
            return response
        if self.world is None:
            fut = Future()
            self._map_waiters.append(fut)
            await fut
        scan_msg = await self._scan_at(stamp)
        points = None
        if scan_msg is not None:
            try:
                points = self._scan_points(scan_msg, start)
            except codec.MessageError as e:
                self.get_logger().error(f"GetPlan at {stamp} ns: malformed /scan ({e}), planning on the map alone")
                self.scanless += 1
        else:
            self.scanless += 1
            self.get_logger().warn(f"GetPlan at {stamp} ns: no scan with that stamp, planning on the map alone")
        try:
            path = self.planner.plan(self.world, start[:2], goal, points)
        except PlanningError as e:
            self.failures += 1
            self.get_logger().warn(f"GetPlan at {stamp} ns: {e}; answering with an empty plan")
            response.plan = codec.encode_path(np.zeros((0, 2)), stamp)
            return response
        self.plans += 1
        response.plan = codec.encode_path(path, stamp)
        self._plan_pub.publish(response.plan)
        return response

    @staticmethod
    def _scan_points(scan_msg, start: np.ndarray) -> np.ndarray:
        """Scan hits in the map frame seen from the request's start pose (Observation.scan_points,
        exactly as the headless loop computes them)."""
        sc = cdr.scan_from_bytes(scan_msg)
        obs = Observation(stamp=sc.stamp, pose=start, velocity=np.zeros(2), scan=sc.ranges, angle_min=sc.angle_min,
                          angle_increment=sc.angle_increment, range_max=sc.range_max, goal=start[:2],
                          range_min=sc.range_min)
        return obs.scan_points()


def main(argv: list[str] | None = None) -> int:
    # The SingleThreadedExecutor: GetPlan's handler is a coroutine (it awaits the map and
    # scan(t_k)), which rclpy's EventsExecutor does not run (it answers with the coroutine).
    return run_node(GlobalPlannerNode, argv, executor="single")


if __name__ == "__main__":
    sys.exit(main())
