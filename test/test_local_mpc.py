"""MPC internals: obstacle circles from the scan, warm start, failure handling, parameters."""
from __future__ import annotations

import numpy as np
import pytest

from arena_planners import mpc
from arena_planners.base import load_planner_params, make_planner
from arena_sim.errors import ConfigError
from local_planner_world import TinyWorld, make_obs


@pytest.fixture(scope="module")
def planner():
    return make_planner("mpc")


def corridor_obs(pose=(0.0, 0.0, 0.0), velocity=(0.0, 0.0)):
    world = TinyWorld(walls=np.array([[-2.0, 0.8, 4.0, 0.8], [-2.0, -0.8, 4.0, -0.8]]),
                      circles=np.array([[1.2, 0.1, 0.0, 0.0, 0.25]]))
    return make_obs(world, pose, velocity, [1.5, 0.0])


def test_circles_are_bounded_nearest_first_and_cover_every_hit():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-2, 2, size=(300, 2))
    circles = mpc.cluster_obstacles(pts, np.zeros(2), 0.2, 1000)
    # Every hit lies inside its cell's circle.
    inside = np.hypot(pts[:, None, 0] - circles[None, :, 0], pts[:, None, 1] - circles[None, :, 1]) \
        <= circles[None, :, 2] + 1e-9
    assert inside.any(axis=1).all()
    assert np.all(circles[:, 2] <= 0.2 * np.sqrt(2) + 1e-9)  # within the cell's diagonal
    few = mpc.cluster_obstacles(pts, np.zeros(2), 0.2, 5)
    assert len(few) == 5
    edge = np.hypot(few[:, 0], few[:, 1]) - few[:, 2]
    all_edge = np.hypot(circles[:, 0], circles[:, 1]) - circles[:, 2]
    assert np.all(np.diff(edge) >= 0) and edge[-1] <= np.sort(all_edge)[4] + 1e-12


def numpy_cluster_obstacles(points, center, cell, max_count):
    """mpc.cluster_obstacles as it was before it was compiled (commit f4df7b2)."""
    if len(points) == 0 or max_count == 0:
        return np.zeros((0, 3))
    key = np.floor(points / cell).astype(np.int64)
    _, idx = np.unique(key[:, 0] * 1_000_003 + key[:, 1], return_inverse=True)
    idx = idx.ravel()
    n = idx.max() + 1
    count = np.bincount(idx, minlength=n)
    cx = np.bincount(idx, points[:, 0], n) / count
    cy = np.bincount(idx, points[:, 1], n) / count
    spread = np.hypot(points[:, 0] - cx[idx], points[:, 1] - cy[idx])
    radius = np.zeros(n)
    np.maximum.at(radius, idx, spread)
    edge = np.hypot(cx - center[0], cy - center[1]) - radius
    order = np.argsort(edge)[:max_count]
    return np.stack([cx[order], cy[order], radius[order]], axis=1)


def test_circles_are_the_numpy_formulation_bit_for_bit():
    rng = np.random.default_rng(2)
    for _ in range(300):
        pts = rng.uniform(-3, 3, size=(int(rng.integers(0, 300)), 2))
        if len(pts) > 4:
            pts[1] = pts[0]  # a repeated hit
        center, cell, k = rng.uniform(-1, 1, 2), float(rng.choice([0.05, 0.2, 1.0])), int(rng.integers(0, 12))
        assert np.array_equal(mpc.cluster_obstacles(pts, center, cell, k), numpy_cluster_obstacles(pts, center, cell, k))


def test_obstacle_circles_come_from_the_scan_inflated_by_robot_and_margin(planner):
    obs = corridor_obs()
    circles = planner.obstacle_circles(obs)
    assert 0 < len(circles) <= planner.params.max_obstacles
    hits = obs.scan_points()
    # Each circle's centre lies among the scan hits (within a cell), and its radius includes
    # robot radius + margin.
    d = np.hypot(hits[:, None, 0] - circles[None, :, 0], hits[:, None, 1] - circles[None, :, 1]).min(axis=0)
    assert np.all(d <= planner.params.obstacle_cell)
    assert np.all(circles[:, 2] >= planner.robot.radius + planner.params.safety_margin)


def test_warm_start_is_the_last_solution_shifted(planner):
    planner.reset()
    obs = corridor_obs()
    planner.compute(obs)
    z_prev, u_prev = planner._guess
    x0 = np.array([*z_prev[0:3, 1], *z_prev[3:5, 1]])
    z, u = planner._initial_guess(x0)
    np.testing.assert_allclose(z[:, 1:-1], z_prev[:, 2:])
    np.testing.assert_allclose(u[:, :-1], u_prev[:, 1:])
    # A heading that wrapped around by 2 pi is brought next to the measured one.
    z, _ = planner._initial_guess(x0 + np.array([0, 0, 2 * np.pi, 0, 0]))
    assert abs(z[2, 1] - (z_prev[2, 2] + 2 * np.pi)) < 1e-9


class FailingSolve:
    """Stands in for the casadi Function: every solve fails (or raises)."""

    def __init__(self, real, raise_error=False):
        self.real, self.raise_error = real, raise_error

    def __call__(self, *args):
        if self.raise_error:
            raise RuntimeError("Error in Function::call for 'mpc': NaN detected")
        return self.real(*args)

    def stats(self):
        return {"success": False, "iter_count": 100}


@pytest.mark.parametrize("raise_error", [False, True])
def test_solver_failure_brakes_and_is_counted(raise_error):
    planner = make_planner("mpc")
    planner._solve = FailingSolve(planner._solve, raise_error)  # warm and cold solves both fail
    planner._solve_cold = FailingSolve(planner._solve_cold, raise_error)
    obs = corridor_obs(velocity=(0.3, 1.5))
    v, w = planner.compute(obs)
    r = planner.robot
    assert planner.failures == 1
    assert v == pytest.approx(0.3 - r.acc_v * r.control_dt) and w == pytest.approx(1.5 - r.acc_w * r.control_dt)
    assert planner._guess is None  # the next solve starts from standing still
    planner.compute(obs.replace(velocity=np.array([0.05, 0.1])))
    assert planner.failures == 2


def test_ipopt_solver_gives_the_same_first_command():
    obs = corridor_obs(velocity=(0.1, 0.0))
    a = make_planner("mpc").compute(obs)
    b = make_planner("mpc", overrides={"solver": "ipopt"}).compute(obs)
    np.testing.assert_allclose(a, b, atol=2e-2)


def test_params_file_holds_every_default():
    assert load_planner_params("mpc") == mpc.MPCParams()


@pytest.mark.parametrize("overrides", [
    {"horizon": 1},
    {"dt": 0.0},
    {"solver": "qpoases"},
    {"max_obstacles": -1},
    {"weight_track": "high"},
    {"safety_margin": -0.1},
    {"bogus": 1},
])
def test_bad_parameters_raise_config_error(overrides):
    with pytest.raises(ConfigError) as e:
        make_planner("mpc", overrides=overrides)
    assert next(iter(overrides)) in str(e.value)
