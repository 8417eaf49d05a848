"""TEB internals: residuals, band resizing, warm start, feasibility, failures, parameters."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from arena_planners import teb
from arena_planners.base import load_planner_params, make_planner
from arena_sim.errors import ConfigError
from local_planner_world import TinyWorld, make_obs


@pytest.fixture(scope="module")
def planner():
    return make_planner("teb")


def free_obs(pose=(0.0, 0.0, 0.0), velocity=(0.0, 0.0), goal=(1.5, 0.0), world=None):
    return make_obs(world or TinyWorld(), pose, velocity, goal)


def test_band_is_initialised_along_the_local_plan(planner):
    obs = free_obs()
    band = planner._init_band(obs)
    assert np.allclose(band.poses[0], obs.pose) and np.allclose(band.poses[-1, :2], obs.subgoal)
    assert np.allclose(band.poses[:, 1], 0.0)  # on the straight plan
    step = np.linalg.norm(np.diff(band.poses[:, :2], axis=0), axis=1)
    assert step.max() <= planner.robot.v_max * planner.params.dt_ref + 1e-9
    assert np.all(band.dts > 0)


def test_resize_keeps_the_time_resolution(planner):
    p = planner.params
    poses = np.column_stack([np.linspace(0, 2, 5), np.zeros(5), np.zeros(5)])
    band = teb.Band(poses, np.array([1.0, 0.05, 0.05, 0.3]))
    out = band
    for _ in range(p.outer_iterations):  # once per outer iteration
        out = planner._resize(out)
    assert np.isclose(out.dts.sum(), band.dts.sum())  # total time is kept
    assert out.dts[0] <= p.dt_ref + p.dt_hysteresis and out.n != band.n
    assert np.allclose(out.poses[0], poses[0]) and np.allclose(out.poses[-1], poses[-1])


def test_residuals_are_zero_for_a_feasible_straight_band(planner):
    """Poses on a straight line at v_max - 2 eps, nothing near: only the time residual is left."""
    p, r = planner.params, planner.robot
    n = 6
    planner._problem(n)
    v = r.v_max - 2 * p.penalty_epsilon
    dts = np.full(n, 0.3)
    x = np.concatenate([[0.0], np.cumsum(v * dts)])
    par = np.concatenate([[0, 0, 0], [x[-1], 0], [v, 0], np.full((n - 1) * p.obstacles_per_pose * 2, teb.FAR)])
    z = np.concatenate([x[1:-1], np.zeros(n - 1), np.zeros(n), dts])
    res = planner.residuals[n](z, par).full().ravel()
    np.testing.assert_allclose(res[:n], np.sqrt(p.weight_time) * dts)
    np.testing.assert_allclose(res[n:], 0.0, atol=1e-9)
    # A pose pushed into an obstacle makes its obstacle residual positive.
    par_hit = par.copy()
    k = p.obstacles_per_pose  # per inner pose: x of its k hits, then their y
    par_hit[7], par_hit[7 + k] = x[1] + 0.1, 0.0  # pose 1's first associated hit, 0.1 m ahead
    res_hit = planner.residuals[n](z, par_hit).full().ravel()
    assert res_hit[8 * n:].max() > 0


def test_lm_step_lowers_the_cost(planner):
    obs = free_obs(world=TinyWorld(circles=np.array([[0.8, 0.05, 0.0, 0.0, 0.2]])))
    band = planner._resize(planner._init_band(obs))
    lm = planner._problem(band.n)
    par = np.concatenate([band.poses[0], band.poses[-1, :2], obs.velocity,
                          planner._associate(band, obs.scan_points()).transpose(0, 2, 1).reshape(-1)])
    z0 = np.concatenate([band.poses[1:-1, 0], band.poses[1:-1, 1], band.poses[1:, 2], band.dts])
    cost0 = float(ca.sumsqr(planner.residuals[band.n](z0, par)))
    _, cost = lm(z0, par)
    assert float(cost) < 0.5 * cost0


def test_warm_start_prunes_passed_poses_and_moves_the_goal(planner):
    planner.reset()
    planner.compute(free_obs(velocity=(0.2, 0.0)))
    band = planner.band
    pose = np.array([*band.poses[2, :2], band.poses[2, 2]])
    new = planner._update_band(free_obs(pose=pose, velocity=(0.3, 0.0), goal=(1.6, 0.0)))
    assert new.n == band.n - 2
    assert np.allclose(new.poses[0], pose) and np.allclose(new.poses[-1, :2], [1.6, 0.0])
    # A subgoal that jumps farther than reinit_distance starts a fresh band along the plan.
    jumped = planner._update_band(free_obs(pose=pose, goal=(1.5, 3.0)))
    assert np.allclose(jumped.poses[0], pose) and np.allclose(jumped.poses[-1, :2], [1.5, 3.0])
    direction = (np.array([1.5, 3.0]) - pose[:2]) / np.linalg.norm(np.array([1.5, 3.0]) - pose[:2])
    offsets = jumped.poses[:, :2] - pose[:2]
    assert np.allclose(offsets[:, 0] * direction[1] - offsets[:, 1] * direction[0], 0.0, atol=1e-9)


def test_band_through_a_wall_is_not_driven(planner):
    """The band can stretch across a wall between two poses; that command is a brake."""
    world = TinyWorld(walls=np.array([[1.0, -5.0, 1.0, 5.0]]))
    planner.reset()
    before = planner.infeasible
    obs = make_obs(world, [0.55, 0.0, 0.0], [0.3, 0.0], [2.0, 0.0])
    v, w = planner.compute(obs)
    assert planner.infeasible == before + 1 and planner.band is None
    assert v == pytest.approx(0.3 - planner.robot.acc_v * planner.robot.control_dt)


def test_solver_failure_brakes_and_is_counted():
    planner = make_planner("teb")

    def broken(n):
        raise RuntimeError("Error in Function::call for 'teb_lm': NaN detected")
    planner._problem = broken
    v, w = planner.compute(free_obs(velocity=(0.3, -1.0)))
    r = planner.robot
    assert planner.failures == 1 and planner.band is None
    assert v == pytest.approx(0.3 - r.acc_v * r.control_dt) and w == pytest.approx(-1.0 + r.acc_w * r.control_dt)


def test_params_file_holds_every_default():
    assert load_planner_params("teb") == teb.TEBParams()


@pytest.mark.parametrize("overrides", [
    {"dt_ref": 0.0},
    {"min_samples": 50},  # above max_samples
    {"outer_iterations": 0},
    {"weight_obstacle": -1.0},
    {"obstacles_per_pose": 1.5},
    {"nope": True},
])
def test_bad_parameters_raise_config_error(overrides):
    with pytest.raises(ConfigError) as e:
        make_planner("teb", overrides=overrides)
    assert next(iter(overrides)) in str(e.value)
