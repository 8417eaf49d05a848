"""Dynamic obstacles: random motion stays in free space, waypoint routes, triggers."""
import math

import numpy as np
import pytest

from arena_sim.collisions import wall_clearance
from arena_sim.scenario import Scenario
from arena_sim.simulation import SimParams, Simulation
from arena_sim.types import RobotParams
from arena_sim.world import World
from sim_helpers import box_world, scenario

ROBOT = RobotParams.load()


def test_random_obstacles_never_enter_walls_and_keep_their_speed():
    world = World.from_name_or_path("office")
    sc = Scenario.random(world, 20, 0.5, ROBOT)
    sim = Simulation(world, sc, ROBOT, SimParams(timeout_s=1000.0))
    obs, _ = sim.reset(3)
    start = obs.obstacles[:, :2].copy()
    prev = start.copy()
    travelled = np.zeros(20)
    worst = np.inf
    (ox, oy), res = world.origin, world.resolution
    for _ in range(2500):
        obs, _ = sim.step(0.0, 0.0)
        xy, r = obs.obstacles[:, :2], obs.obstacles[:, 4]
        step = np.hypot(*(xy - prev).T)
        assert np.all(step <= 0.5 * 0.1 + 1e-9)
        travelled += step
        prev = xy.copy()
        clear = np.array([wall_clearance(world.distance, ox, oy, res, x, y, 2.0) for x, y in xy]) - r
        worst = min(worst, clear.min())
    assert worst >= -0.003  # segments are checked at res/4 spacing: at most res/25 below the radius
    assert np.all(travelled > 20.0)  # they wander, and do not get stuck
    spread = np.hypot(*(obs.obstacles[:, :2] - start).T)
    assert np.median(spread) > 1.0


def _one(world, **group):
    g = {"count": 1, "radius": 0.2, "speed": 0.5, "motion": "waypoints"}
    g.update(group)
    return scenario(world, start=[0.5, 0.5, 0.0], goal=[0.5, 1.5], obstacles=[g])


def test_yoyo_and_loop_routes():
    world = box_world(4.0, 4.0)
    wps = [[1.5, 1.0], [3.0, 1.0], [3.0, 3.0]]
    sim = Simulation(world, _one(world, waypoints=wps, mode="yoyo"), ROBOT, SimParams())
    sim.reset(0)
    xs = []
    for _ in range(150):  # 0.05 m per step, route 3.5 m each way
        obs, _ = sim.step(0.0, 0.0)
        x, y = obs.obstacles[0, :2]
        on_leg1 = abs(y - 1.0) < 1e-9 and 1.5 - 1e-9 <= x <= 3.0 + 1e-9
        on_leg2 = abs(x - 3.0) < 1e-9 and 1.0 - 1e-9 <= y <= 3.0 + 1e-9
        assert on_leg1 or on_leg2
        xs.append((x, y))
    xy = np.array(xs)
    assert xy[:, 1].max() == pytest.approx(3.0, abs=0.051)  # reached the end
    assert xy[-1, 0] < 2.0  # and came back along the first leg (7 m in 7.5 m of travel)
    assert np.hypot(*np.diff(xy, axis=0).T) == pytest.approx(0.05)  # exact speed round the corners
    # Loop: the closing leg goes straight from the last waypoint back to the first.
    sim = Simulation(world, _one(world, waypoints=wps, mode="loop"), ROBOT, SimParams())
    sim.reset(0)
    diag = []
    for _ in range(120):
        obs, _ = sim.step(0.0, 0.0)
        x, y = obs.obstacles[0, :2]
        if x < 3.0 - 1e-6 and y > 1.0 + 1e-6:
            diag.append((x, y))
    assert diag and np.allclose([y - 1.0 - (x - 1.5) * 4 / 3 for x, y in diag], 0.0, atol=1e-9)


def test_group_spreads_obstacles_along_route_and_jitter_varies_per_episode():
    world = box_world(6.0, 4.0)
    route = [[1.0, 2.0], [5.0, 2.0]]
    sim = Simulation(world, _one(world, count=4, waypoints=route, mode="yoyo"), ROBOT, SimParams())
    exact, _ = sim.reset(0)
    # Four obstacles a quarter of the 8 m yoyo route apart: x = 1, 3, 5, 3 (returning).
    assert exact.obstacles[:, 0] == pytest.approx([1.0, 3.0, 5.0, 3.0], abs=1e-9)
    nxt, _ = sim.step(0.0, 0.0)
    assert np.sign(nxt.obstacles[:, 0] - exact.obstacles[:, 0]).tolist() == [1, 1, -1, -1]
    # With jitter each obstacle's route is shifted by at most `jitter` in x and y, anew each episode.
    sim = Simulation(world, _one(world, count=4, waypoints=route, mode="yoyo", jitter=0.4), ROBOT, SimParams())
    a, _ = sim.reset(0)
    b, _ = sim.reset(1)
    assert not np.array_equal(a.obstacles[:, :2], b.obstacles[:, :2])
    for o in (a, b):
        assert np.all(np.abs(o.obstacles[:, :2] - exact.obstacles[:, :2]) <= 0.4 + 1e-9)


def test_phase_sets_where_a_group_starts_and_random_draws_it_per_episode_away_from_the_robot():
    world = box_world(6.0, 4.0)
    route = [[1.0, 2.0], [5.0, 2.0]]
    sim = Simulation(world, _one(world, count=2, waypoints=route, mode="yoyo", phase=0.125), ROBOT, SimParams())
    o, _ = sim.reset(0)  # an eighth of the 8 m yoyo cycle (1 m), then half a cycle further (x = 4, returning)
    assert o.obstacles[:, 0] == pytest.approx([2.0, 4.0], abs=1e-9)
    sim = Simulation(world, _one(world, count=1, waypoints=route, mode="yoyo", phase="random"), ROBOT, SimParams())
    xs = [sim.reset(e)[0].obstacles[0, 0] for e in range(40)]
    assert len(set(np.round(xs, 6))) == 40 and min(xs) < 1.8 and max(xs) > 4.2  # spread over the route
    assert xs == [sim.reset(e)[0].obstacles[0, 0] for e in range(40)]  # seeded: repeats exactly
    # A route through the robot's start: the drawn phase keeps the obstacle clear of it.
    near = [[0.5, 0.5], [5.0, 0.5]]
    sim = Simulation(world, _one(world, count=1, waypoints=near, mode="yoyo", phase="random"), ROBOT, SimParams())
    for e in range(20):
        p = sim.reset(e)[0].obstacles[0, :2]
        assert np.hypot(*(p - [0.5, 0.5])) >= ROBOT.radius + 0.2 + SimParams().obstacle_start_clearance


def test_trigger_holds_obstacle_until_robot_comes_near():
    world = box_world(6.0, 2.0)
    sc = scenario(world, start=[0.5, 1.0, 0.0], goal=[5.5, 1.0], obstacles=[
        {"count": 1, "radius": 0.2, "speed": 0.3, "motion": "waypoints", "waypoints": [[4.0, 0.4], [4.0, 1.6]],
         "trigger": {"position": [3.0, 1.0], "range": 1.0}}])
    sim = Simulation(world, sc, ROBOT, SimParams())
    sim.reset(0)
    for _ in range(200):
        obs, _ = sim.step(0.3, 0.0)
        moving = np.hypot(*obs.obstacles[0, 2:4]) > 0
        if obs.pose[0] < 2.0 - 0.03:
            assert not moving
        if obs.pose[0] > 2.1:
            assert moving
            break
    else:
        pytest.fail("robot never reached the trigger")


def test_obstacle_trigger_on_own_position():
    world = box_world(6.0, 2.0)
    sc = scenario(world, start=[0.5, 1.0, 0.0], goal=[5.5, 1.0], obstacles=[
        {"count": 1, "radius": 0.2, "speed": 0.3, "motion": "waypoints", "waypoints": [[3.0, 0.4], [3.0, 1.6]],
         "trigger": {"position": "obstacle", "range": 1.5}}])
    sim = Simulation(world, sc, ROBOT, SimParams())
    obs, _ = sim.reset(0)
    for _ in range(100):
        obs, _ = sim.step(0.3, 0.0)
        if math.hypot(obs.pose[0] - 3.0, obs.pose[1] - 0.4) > 1.6:
            assert np.hypot(*obs.obstacles[0, 2:4]) == 0.0
    assert np.hypot(*obs.obstacles[0, 2:4]) > 0.0
