"""CADRL's plan following: the carrot on the local plan, and which agents the lidar lets it see."""
from __future__ import annotations

import math

import numpy as np
import pytest

from arena_planners.base import make_planner
from arena_planners.cadrl.carrot import plan_carrot
from arena_planners.cadrl.visibility import visible_agents
from arena_sim.errors import ConfigError
from arena_sim.types import Observation, RobotParams

# A plan that runs 1.5 m east, then turns north through a "door" at x = 1.5.
CORNER = np.array([[0.0, 0.0], [0.5, 0.0], [1.5, 0.0], [1.5, 0.5], [1.5, 1.5]])


def test_the_carrot_stops_at_the_corner_a_straight_line_beyond_it_would_cut():
    assert np.array_equal(plan_carrot(np.zeros(2), CORNER, 0.1), [1.5, 0.0])
    # A wide tolerance lets the line cut the corner: the plan's end, as without a carrot.
    assert np.array_equal(plan_carrot(np.zeros(2), CORNER, 5.0), [1.5, 1.5])


def test_a_straight_plan_gives_its_end_and_short_plans_their_last_point():
    straight = np.array([[0.0, 0.0], [0.4, 0.01], [0.9, -0.01], [1.55, 0.0]])
    assert np.array_equal(plan_carrot(np.array([0.0, 0.05]), straight, 0.05), [1.55, 0.0])
    assert np.array_equal(plan_carrot(np.zeros(2), straight[:2], 0.05), [0.4, 0.01])
    assert np.array_equal(plan_carrot(np.zeros(2), straight[:1], 0.05), [0.0, 0.0])


def test_the_carrot_is_the_first_failure_not_a_later_vertex_that_passes_again():
    # Past the zig-zag the line to the far end passes again; the carrot must not jump there.
    zigzag = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.4], [2.0, 0.4], [4.0, 0.8]])
    assert np.array_equal(plan_carrot(np.zeros(2), zigzag, 0.3), [1.0, 0.0])
    assert np.array_equal(plan_carrot(np.zeros(2), zigzag[[0, 1, 3, 4]], 0.3), [4.0, 0.8])


def test_the_first_vertex_is_not_tested_the_robot_may_be_off_the_path():
    plan = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    assert np.array_equal(plan_carrot(np.array([0.0, 0.5]), plan, 0.3), [2.0, 0.0])


def _scan(ranges_by_beam: dict[int, float]) -> np.ndarray:
    scan = np.full(360, np.inf, dtype=np.float32)
    for i, r in ranges_by_beam.items():
        scan[i] = r
    return scan


def test_an_agent_behind_a_wall_is_hidden_one_in_the_open_is_seen():
    pose = np.array([0.0, 0.0, 0.0])
    # angle_min -pi, 1 degree per beam: bearing 0 is beam 180, bearing +90 degrees is beam 270.
    agents = np.array([[2.0, 0.0, 0.0, 0.0, 0.3],  # ahead, its disc returns the beams at 1.7 m
                       [0.0, 2.0, 0.0, 0.0, 0.3]])  # to the left, behind a wall at 1.0 m
    scan = _scan({**{180 + d: 1.7 for d in range(-9, 10)}, **{270 + d: 1.0 for d in range(-12, 13)}})
    seen = visible_agents(pose, agents, scan, -math.pi, math.pi / 180, 3.5)
    assert seen.tolist() == [True, False]


def test_an_agent_beyond_the_lidar_range_counts_as_seen_unless_a_wall_is_in_between():
    pose = np.array([0.0, 0.0, math.pi / 2])  # facing +y: the agent at +x is at bearing -90, beam 90
    far = np.array([[5.0, 0.0, 0.0, 0.0, 0.3]])
    assert visible_agents(pose, far, _scan({}), -math.pi, math.pi / 180, 3.5).tolist() == [True]
    walled = _scan({90 + d: 2.0 for d in range(-5, 6)})
    assert visible_agents(pose, far, walled, -math.pi, math.pi / 180, 3.5).tolist() == [False]


def test_a_partly_hidden_agent_is_seen_through_the_beams_that_reach_it():
    pose = np.zeros(3)
    agent = np.array([[2.0, 0.0, 0.0, 0.0, 0.3]])  # about +-8.6 degrees wide
    scan = _scan({**{180 + d: 1.0 for d in range(-9, 6)}, **{180 + d: 1.7 for d in range(6, 10)}})
    assert visible_agents(pose, agent, scan, -math.pi, math.pi / 180, 3.5).tolist() == [True]


def _observation(pose, scan, obstacles, plan):
    return Observation(stamp=0, pose=np.asarray(pose, float), velocity=np.zeros(2), scan=scan,
                       angle_min=-math.pi, angle_increment=2 * math.pi / 360, range_max=3.5,
                       goal=np.asarray(plan[-1], float), subgoal=np.asarray(plan[-1], float),
                       local_plan=np.asarray(plan, float), obstacles=np.asarray(obstacles, float).reshape(-1, 5))


def test_the_planner_steers_at_the_carrot_and_ignores_hidden_agents():
    robot = RobotParams.load()
    plain = make_planner("cadrl", robot)
    following = make_planner("cadrl", robot, overrides={"plan_tolerance": 0.05, "hide_occluded": True})
    scan = _scan({270 + d: 0.5 for d in range(-40, 41)})  # a wall 0.5 m to the left
    hidden = [[0.0, 1.2, 0.0, -0.2, 0.3]]
    carrot_obs = _observation([0.0, 0.0, 0.0], scan, np.zeros((0, 5)), [CORNER[2]])
    assert np.array_equal(following.action(_observation([0.0, 0.0, 0.0], scan, hidden, CORNER)),
                          plain.action(carrot_obs.replace(subgoal=CORNER[2].copy())))


def test_bad_plan_following_parameters_are_config_errors():
    robot = RobotParams.load()
    with pytest.raises(ConfigError):
        make_planner("cadrl", robot, overrides={"plan_tolerance": -0.1})
    with pytest.raises(ConfigError):
        make_planner("cadrl", robot, overrides={"hide_occluded": "sometimes"})



def test_the_shipped_model_follows_a_straight_plan_with_no_agent_in_sight():
    # The subgoal 1.5 m ahead on the line y = 0, as the spatial horizon gives it; the robot starts
    # 0.3 m beside it. A model trained only among agents circled away here (models/HISTORY.md).
    robot = RobotParams.load()
    planner = make_planner("cadrl", robot)
    x, y, th, vel, seconds = 0.0, 0.3, 0.0, np.zeros(2), 40.0
    late = []
    for k in range(int(seconds / robot.control_dt)):
        obs = _observation([x, y, th], _scan({}), np.zeros((0, 5)), [[x + 1.5, 0.0]]).replace(velocity=vel)
        v, w = planner.compute(obs)
        vel = np.array([v, w])
        th += w * robot.control_dt
        x, y = x + v * math.cos(th) * robot.control_dt, y + v * math.sin(th) * robot.control_dt
        if k * robot.control_dt >= seconds / 2:
            late.append(abs(y))
    assert x >= 0.5 * seconds * robot.v_max
    assert max(late) <= 0.5
