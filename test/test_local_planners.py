"""Closed-loop behaviour every conventional local planner must show, in the core (no ROS).

Each planner drives an exact unicycle in a tiny analytic world (local_planner_world.py): the
scan is computed from walls and circles, the local plan is the global path from the robot on.
Every command of every run is checked against the robot limits and the acceleration window.
"""
from __future__ import annotations

import numpy as np
import pytest

from arena_planners.base import make_planner
from arena_sim.types import RobotParams
from local_planner_world import TinyWorld, closed_loop

PLANNERS = ["dwa", "mpc", "teb"]
ROBOT = RobotParams.load()
EPS = 1e-6


@pytest.fixture(params=PLANNERS, scope="module")
def planner(request):
    # Built once per module (MPC builds its NLP); closed_loop calls reset() before each run.
    return make_planner(request.param, ROBOT)


def assert_commands_valid(run, robot=ROBOT):
    v, w = run.commands[:, 0], run.commands[:, 1]
    assert np.all(np.isfinite(run.commands))
    assert np.all(v >= robot.v_min - EPS) and np.all(v <= robot.v_max + EPS)
    assert np.all(np.abs(w) <= robot.w_max + EPS)
    dv = np.abs(v - run.velocities[:, 0])
    dw = np.abs(w - run.velocities[:, 1])
    assert np.all(dv <= robot.acc_v * robot.control_dt + EPS), dv.max()
    assert np.all(dw <= robot.acc_w * robot.control_dt + EPS), dw.max()


def blind_gap(world, start, goal, steps):
    """Smallest disc gap of a robot driving straight at v_max, ignoring obstacles."""
    class Straight:
        def reset(self):
            pass

        def compute(self, obs):
            return ROBOT.v_max, 0.0
    return closed_loop(Straight(), world, start, goal, steps).min_gap(ROBOT.radius)


@pytest.mark.parametrize("theta", [0.0, np.pi / 2])
def test_reaches_subgoal_2m_ahead_in_free_space(planner, theta):
    run = closed_loop(planner, TinyWorld(), [0.0, 0.0, theta], [2.0, 0.0], 200)
    assert run.reached_step is not None, run.poses[-1]
    # 2 m at 0.3 m/s is 6.7 s; a detour-free drive takes well under twice that.
    assert run.reached_step * ROBOT.control_dt < 13.0
    assert_commands_valid(run)


def test_stops_before_a_wall_across_the_way(planner):
    world = TinyWorld(walls=np.array([[1.0, -5.0, 1.0, 5.0]]))
    assert blind_gap(world, [0, 0, 0], [2, 0], 100) < 0
    run = closed_loop(planner, world, [0.0, 0.0, 0.0], [2.0, 0.0], 150)
    assert run.min_gap(ROBOT.radius) > 0.0
    assert run.reached_step is None
    assert_commands_valid(run)


def test_steers_around_a_short_wall_along_the_plan(planner):
    world = TinyWorld(walls=np.array([[1.0, -0.6, 1.0, 0.4]]))
    # The global path goes around the wall's end, as A* with the scan marked would plan it.
    path = np.array([[0.0, 0.0], [0.4, 0.9], [1.6, 0.9], [2.0, 0.0]])
    run = closed_loop(planner, world, [0.0, 0.0, 0.0], [2.0, 0.0], 300, path=path)
    assert run.min_gap(ROBOT.radius) > 0.0
    assert run.reached_step is not None, run.poses[-1]
    assert_commands_valid(run)


@pytest.mark.parametrize("x_cross, speed, y0", [(1.2, 0.2, 1.0), (1.5, 0.2, 0.6)])
@pytest.mark.parametrize("side", [-1, 1], ids=["from_right", "from_left"])
def test_avoids_a_crossing_obstacle(planner, x_cross, speed, y0, side, request):
    """A disc (r 0.3 m) crosses the robot's way at x_cross, timed so a blind robot is hit."""
    if planner.name == "teb" and (x_cross, speed, y0) == (1.2, 0.2, 1.0):
        # Known limit: the time-optimal band plans against a static snapshot of the scan and
        # skims the disc, which then walks into the robot from the side.
        request.applymarker(pytest.mark.xfail(strict=True, reason="TEB sees the crossing disc as static"))
    world = TinyWorld(circles=np.array([[x_cross, side * y0, 0.0, -side * speed, 0.3]]))
    assert blind_gap(world, [0, 0, 0], [2.5, 0], 150) < 0  # the crossing is a real threat
    run = closed_loop(planner, world, [0.0, 0.0, 0.0], [2.5, 0.0], 300)
    assert run.min_gap(ROBOT.radius) > 0.0
    assert run.reached_step is not None, run.poses[-1]
    assert_commands_valid(run)


@pytest.mark.parametrize("case", ["wall_beside", "obstacle_ahead"])
def test_recovers_from_a_start_inside_the_margin(planner, case):
    if case == "wall_beside":  # 2 cm between the disc and a wall on its left
        world = TinyWorld(walls=np.array([[-1.0, ROBOT.radius + 0.02, 3.0, ROBOT.radius + 0.02]]))
        path, goal = np.array([[0.0, 0.0], [0.5, -0.3], [2.0, -0.3]]), [2.0, -0.3]
    else:  # 2 cm between the disc and an obstacle dead ahead; the plan goes around it
        world = TinyWorld(circles=np.array([[ROBOT.radius + 0.32, 0.0, 0.0, 0.0, 0.3]]))
        path, goal = np.array([[0.0, 0.0], [0.3, -0.7], [1.0, -0.7], [2.0, 0.0]]), [2.0, 0.0]
    run = closed_loop(planner, world, [0.0, 0.0, 0.0], goal, 350, path=path)
    assert run.min_gap(ROBOT.radius) > 0.0
    # It leaves its safety margin within 3 s.
    gap = run.clearance - ROBOT.radius
    margin = getattr(planner.params, "safety_margin", None)
    margin = planner.params.min_obstacle_dist if margin is None else margin  # TEB's name for it
    assert np.any(gap[: int(3.0 / ROBOT.control_dt) + 1] > margin)
    assert run.reached_step is not None, run.poses[-1]
    assert_commands_valid(run)


def test_commands_stay_in_the_window_from_any_velocity(planner):
    """Random observations with random current velocities (some beyond the limits)."""
    rng = np.random.default_rng(3)
    from local_planner_world import make_obs
    world = TinyWorld(walls=np.array([[-2.0, 1.0, 3.0, 1.0], [-2.0, -1.0, 3.0, -1.0]]),
                      circles=np.array([[1.0, 0.3, 0.0, 0.0, 0.25]]))
    for _ in range(25):
        vel = np.array([rng.uniform(-0.1, 0.4), rng.uniform(-3.0, 3.0)])
        pose = np.array([rng.uniform(-0.5, 0.3), rng.uniform(-0.5, 0.5), rng.uniform(-np.pi, np.pi)])
        obs = make_obs(world, pose, vel, [2.0, 0.0])
        v, w = planner.compute(obs)
        assert ROBOT.v_min - EPS <= v <= ROBOT.v_max + EPS and abs(w) <= ROBOT.w_max + EPS
        # Inside the limits, and as close to the window as the limits allow.
        v_lo = np.clip(vel[0] - ROBOT.acc_v * ROBOT.control_dt, ROBOT.v_min, ROBOT.v_max)
        v_hi = np.clip(vel[0] + ROBOT.acc_v * ROBOT.control_dt, ROBOT.v_min, ROBOT.v_max)
        w_lo = np.clip(vel[1] - ROBOT.acc_w * ROBOT.control_dt, -ROBOT.w_max, ROBOT.w_max)
        w_hi = np.clip(vel[1] + ROBOT.acc_w * ROBOT.control_dt, -ROBOT.w_max, ROBOT.w_max)
        assert v_lo - EPS <= v <= v_hi + EPS and w_lo - EPS <= w <= w_hi + EPS
