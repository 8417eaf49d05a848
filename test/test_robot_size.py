"""Every quantity that depends on the robot's size follows params/robot.yaml's radius.

Issue 13: the robot became the TurtleBot3 Burger (radius 0.113 m). Each check builds the part
with two radii and sees its size-dependent quantity move with the radius by exactly the change.
"""
import dataclasses

import numpy as np
import pytest

from arena_planners.astar import AStarParams, AStarPlanner
from arena_planners.base import make_planner
from arena_sim.episodes import robot_free_mask
from arena_sim.errors import ScenarioError
from arena_sim.simulation import SimParams, Simulation
from arena_sim.types import Observation, RobotParams
from sim_helpers import box_world, scenario

SMALL, LARGE = 0.113, 0.3


def robot(radius: float) -> RobotParams:
    return dataclasses.replace(RobotParams.load(), radius=radius)


def test_the_shipped_robot_is_the_burger():
    assert RobotParams.load().radius == 0.113 and RobotParams().radius == 0.113


def test_global_planner_inflation_follows_the_radius():
    a, b = (AStarPlanner(robot(r), AStarParams()) for r in (SMALL, LARGE))
    assert b.inflation_radius - a.inflation_radius == pytest.approx(LARGE - SMALL)
    world = box_world(4.0, 2.0)
    blocked = [p.blocked_grid(world).mean() for p in (a, b)]
    assert blocked[0] < blocked[1]  # a wider robot blocks more of the room


@pytest.mark.parametrize("name", ["dwa", "mpc", "teb"])
def test_local_planner_clearance_follows_the_radius(name):
    a, b = (make_planner(name, robot(r)) for r in (SMALL, LARGE))
    assert b.keep_out - a.keep_out == pytest.approx(LARGE - SMALL)
    assert a.keep_out > SMALL


def test_mpc_keep_out_circles_follow_the_radius():
    scan = np.full(360, np.inf, dtype=np.float32)
    scan[180] = 1.0  # one hit 1 m straight ahead (beam 180 of 360 from -pi points forward)
    obs = Observation(stamp=0, pose=np.zeros(3), velocity=np.zeros(2), scan=scan, angle_min=-np.pi,
                      angle_increment=2 * np.pi / 360, range_max=3.5, goal=np.array([3.0, 0.0]),
                      subgoal=np.array([2.0, 0.0]), local_plan=np.array([[0.0, 0.0], [2.0, 0.0]]))
    radii = [make_planner("mpc", robot(r)).obstacle_circles(obs)[0, 2] for r in (SMALL, LARGE)]
    assert radii[1] - radii[0] == pytest.approx(LARGE - SMALL)


def test_drl_danger_zone_follows_the_radius():
    from arena_planners.drl.reward import RewardParams
    from arena_planners.training.env import ArenaWorlds, EnvParams

    seen = set()
    for r in (SMALL, LARGE):
        worlds = ArenaWorlds(4, env=EnvParams(subgoal="goal"), robot=robot(r), reward=RewardParams(safe_clearance=0.6))
        worlds.seed(3)
        for i in range(4):
            worlds.reset_world(i)
        p = worlds.reward_params
        for _ in range(30):
            _, _, _, _, terms, _ = worlds.step(np.zeros((4, 2)))
            gap = np.minimum(worlds.sim.scan.min(axis=1), 3.5) - r  # after the step
            np.testing.assert_array_equal(terms["danger"], np.where(gap < p.safe_clearance, p.danger, 0.0))
            seen.update(terms["danger"].tolist())
        worlds.close()
    assert seen == {0.0, p.danger}  # both sides of the threshold were met


@pytest.mark.parametrize("radius", [SMALL, LARGE])
def test_simulator_collisions_and_walls_use_the_radius(radius):
    world = box_world(6.0, 2.0)
    rp = robot(radius)
    sim = Simulation(world, scenario(world, rp, start=[3.0, 1.0, 0.0], goal=[1.0, 1.0]), rp, SimParams())
    sim.reset(0)
    events = []
    for _ in range(150):  # drive into the east wall (inner face at x = 5.95 m)
        _, ev = sim.step(0.3, 0.0)
        events += ev
    assert sim.wall_clearance() == pytest.approx(radius, abs=1e-3)  # stopped at contact, not before
    assert sum(e["type"] == "collision" for e in events) == 1


def test_free_space_and_scenario_checks_use_the_radius():
    world = box_world(4.0, 1.0)  # 0.9 m of free width
    small, large = (robot_free_mask(world, r).sum() for r in (SMALL, LARGE))
    assert small > large > 0
    scenario(world, robot(SMALL), start=[0.5, 0.5, 0.0], goal=[3.5, 0.5])
    with pytest.raises(ScenarioError):  # a 0.9 m wide robot does not fit
        scenario(world, robot(0.45), start=[0.5, 0.5, 0.0], goal=[3.5, 0.5])


@pytest.mark.parametrize("radius", [SMALL, LARGE])
def test_obstacles_spawn_clear_of_the_robot_by_its_radius(radius):
    world = box_world(6.0, 6.0)
    rp = robot(radius)
    sc = scenario(world, rp, start=[3.0, 3.0, 0.0], goal=[5.0, 5.0],
                  obstacles=[{"count": 12, "radius": 0.3, "speed": 0.2, "motion": "random"}])
    sim = Simulation(world, sc, rp, SimParams(obstacle_start_clearance=0.2))
    for seed in range(5):
        obs, _ = sim.reset(seed)
        xy = obs.obstacles[:, :2]
        assert len(xy) == 12
        assert np.all(np.hypot(xy[:, 0] - 3.0, xy[:, 1] - 3.0) >= radius + 0.3 + 0.2 - 1e-9)
