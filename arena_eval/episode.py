"""One headless episode: the cores of the ROS graph called in one process, in its step order.

Per observation t_k, exactly as the lockstep graph does it (ARCHITECTURE.md, contracts):
1. the simulator's observation passes the wire's round trip (what /odom, /scan, /goal_pose
   deliver: float32 scan, yaw -> quaternion -> yaw; ``wire``: through the serialized bytes, or
   the same roundings computed directly, see WIRES);
2. waypoint step: ``reason = waypoint.needs_plan(pose, t_k)``; if set, the global planner
   plans from start = pose(t_k) (as the GetPlan request carries it) with scan(t_k), the plan
   crosses the wire (nav_msgs/Path) and ``waypoint.set_plan(path, t_k)``; every replan but
   the initial one emits a ``replan`` event; then ``subgoal, local_plan = waypoint.update``;
   an unreachable goal (PlanningError) calls ``waypoint.plan_failed(t_k)``: the old plan
   stays (without one the subgoal is the goal, local_plan = [pose, goal]) and the next
   request waits t_lim;
3. the local planner computes (v, w) from the observation it would assemble from /odom,
   /scan, /goal_pose, /subgoal, /local_plan (and /obstacles if it needs ground truth);
4. the command crosses the wire (/cmd_vel) and the simulator steps.
A terminal observation (goal, timeout) awaits no command.

``tap(topic, msg)`` (headless recording) receives the messages the ROS graph would publish, built
by the same codec calls the nodes make: the simulator's /odom, /scan, /clock, /obstacles per
observation (the terminal one too), /goal_pose and its events; the global planner's /plan; the
waypoint's /subgoal, /local_plan and replan events; the local planner's /cmd_vel.
"""
from __future__ import annotations

from typing import Any, Callable

import numpy as np

from arena_sim.errors import PlanningError
from arena_sim.events import replan_event


class _NoCodec:
    """Round trips that change nothing (``wire="none"``: faster, not wire-exact)."""

    @staticmethod
    def roundtrip_observation(obs):
        return obs

    @staticmethod
    def roundtrip_command(v, w, stamp):
        return float(v), float(w)

    @staticmethod
    def roundtrip_plan(path, stamp=0):
        return np.asarray(path, dtype=float)

    @staticmethod
    def roundtrip_pose(pose, stamp=0):
        return np.asarray(pose, dtype=float)

    @staticmethod
    def roundtrip_obstacles(obstacles, stamp=0):
        return np.asarray(obstacles, dtype=float)


# How the loop passes values between its cores (module docstring, steps 1-4):
# "bytes": through the serialized messages the nodes exchange (arena_sim.cdr), for comparisons
#   with ROS mode; "values": the same roundings computed directly (arena_sim.wire_values, tested
#   to give the same rows), for sweeps; "messages": through rclpy's message objects
#   (arena_sim.codec, the reference the others equal bit for bit); "none": unrounded (tests of the
#   cores alone).
WIRES = ("bytes", "values", "messages", "none")


def _wire(mode: str):
    if mode == "none":
        return _NoCodec
    if mode == "values":
        from arena_sim import wire_values
        return wire_values
    if mode in ("bytes", "messages"):  # both import rclpy's message types: only when asked for
        from arena_sim import cdr, codec
        return cdr if mode == "bytes" else codec
    raise ValueError(f"wire '{mode}' must be one of {', '.join(WIRES)}")


def waypoint_step(obs, waypoint, global_planner, world, wire, episode: int,
                  tap: Callable[[str, Any], None] | None = None) -> tuple[np.ndarray, np.ndarray, list]:
    """The intermediate planner's answer to observation ``obs`` (already round-tripped).

    Returns (subgoal (2,), local_plan (N, 2), events) in the map frame; ``tap`` gets /plan.
    """
    events = []
    stamp = obs.stamp
    reason = waypoint.needs_plan(obs.pose, stamp)
    if reason:
        # GetPlan: the request's start pose and the planner's scan(t_k), both as received.
        start = wire.roundtrip_pose(obs.pose, stamp)
        scan_points = obs.replace(pose=np.asarray(start, dtype=float)).scan_points()
        try:
            path = global_planner.plan(world, start[:2], obs.goal, scan_points)
        except PlanningError:
            # Unreachable for now: keep the old plan, if any, and retry after t_lim.
            waypoint.plan_failed(stamp)
        else:
            if tap is not None:
                from arena_sim import codec
                tap("/plan", codec.encode_path(path, stamp))
            waypoint.set_plan(wire.roundtrip_plan(path, stamp), stamp)
        if reason != "initial":
            events.append(replan_event(episode, stamp, reason))
    # Without any plan yet, update() answers the goal and [robot, goal].
    subgoal, local_plan = waypoint.update(obs.pose, stamp)
    return np.asarray(subgoal, dtype=float), np.asarray(local_plan, dtype=float), events


def _tap_observation(tap, codec, obs, scan_time: float) -> None:
    """What the simulator node publishes for one observation."""
    tap("/odom", codec.encode_odom(obs))
    tap("/scan", codec.encode_scan(obs, scan_time))
    tap("/clock", codec.encode_clock(obs.stamp))
    tap("/obstacles", codec.encode_obstacles(obs.obstacles, obs.stamp))


def run_episode(sim, waypoint, global_planner, local_planner, seed, episode: int,
                wire: str = "bytes", world=None,
                on_step: Callable[[Any], None] | None = None,
                tap: Callable[[str, Any], None] | None = None) -> list[dict]:
    """Run one episode to its end; return all its events in order (episode_start ... episode_end).

    ``sim`` is an ``arena_sim.simulation.Simulation``; ``seed`` an int or SeedSequence (see
    arena_sim.seeds); ``world`` defaults to ``sim.world`` (the map the global planner
    sees). ``on_step(obs)`` is called with each observation the local planner gets.
    """
    wire = _wire("bytes" if wire == "none" and tap is not None else wire)
    if tap is not None:
        from arena_sim import codec  # the messages the nodes publish, for the tap
    world = world if world is not None else sim.world
    sim_obs, events = sim.reset(seed, episode)
    events = list(events)
    scan_time = sim.robot.control_dt
    if tap is not None:
        for ev in events:
            tap("/arena/events", codec.encode_event(ev))
        tap("/goal_pose", codec.encode_goal(sim_obs.goal, sim_obs.stamp))
        _tap_observation(tap, codec, sim_obs, scan_time)
    local_planner.reset()
    waypoint.reset(np.asarray(sim_obs.goal, dtype=float))
    needs_obstacles = bool(getattr(local_planner, "needs_obstacles", False))
    while not sim.done:
        t = sim_obs.stamp
        obs = wire.roundtrip_observation(sim_obs.replace(subgoal=None, local_plan=None, obstacles=None))
        subgoal, local_plan, wp_events = waypoint_step(obs, waypoint, global_planner, world, wire, episode, tap)
        events.extend(wp_events)
        if tap is not None:
            for ev in wp_events:
                tap("/arena/events", codec.encode_event(ev))
            tap("/subgoal", codec.encode_subgoal(subgoal, t))
            tap("/local_plan", codec.encode_path(local_plan, t))
        # What the local-planner node assembles from its topics for stamp t_k: the same
        # /odom, /scan, /goal_pose plus /subgoal, /local_plan (and /obstacles) as received.
        obstacles = None
        if needs_obstacles and sim_obs.obstacles is not None:
            obstacles = wire.roundtrip_obstacles(sim_obs.obstacles, t)
        planner_obs = obs.replace(subgoal=wire.roundtrip_pose(subgoal, t)[:2],
                                  local_plan=wire.roundtrip_plan(local_plan, t), obstacles=obstacles)
        if on_step is not None:
            on_step(planner_obs)
        v, w = local_planner.compute(planner_obs)
        if tap is not None:
            tap("/cmd_vel", codec.encode_command(v, w, t))
        v, w = wire.roundtrip_command(v, w, planner_obs.stamp)[:2]
        sim_obs, step_events = sim.step(v, w)
        events.extend(step_events)
        if tap is not None:
            for ev in step_events:
                tap("/arena/events", codec.encode_event(ev))
            _tap_observation(tap, codec, sim_obs, scan_time)
    return events
