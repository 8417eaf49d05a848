"""DWA internals: exact arc geometry, the dynamic window, and its parameter file."""
from __future__ import annotations

import numpy as np
import pytest

from arena_planners import dwa
from arena_planners.base import load_planner_params, make_planner
from arena_sim.errors import ConfigError
from arena_sim.robot import clip_command, command_window, limits_array
from arena_sim.types import RobotParams


def sampled_geometry(v, w, t, pts, m, n=4000):
    """Brute force: dense points along each arc."""
    ts = np.linspace(0.0, t, n)
    out = []
    for vi, wi in zip(v, w):
        x, y, _ = dwa.arc_ends(np.full(n, vi), np.full(n, wi), ts)
        d = np.sqrt((x[:, None] - pts[None, :, 0]) ** 2 + (y[:, None] - pts[None, :, 1]) ** 2)
        dmin = d.min()
        inside = (d < m).any(axis=1)
        step = np.hypot(np.diff(x), np.diff(y))
        length = np.concatenate([[0.0], np.cumsum(step)])
        contact = length[np.argmax(inside)] if inside.any() else np.inf
        out.append((dmin, d[-1].min(), contact))
    return np.array(out)


def test_arc_geometry_matches_dense_sampling():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1.5, 1.5, size=(40, 2))
    pts = pts[np.linalg.norm(pts, axis=1) > 0.4]  # none within contact distance at the start
    v = np.array([0.0, 0.3, 0.3, 0.3, 0.1, 0.25, -0.2, 0.3])
    w = np.array([1.0, 0.0, 0.5, -0.5, 2.7, -2.0, 0.7, 1e-12])
    clear, d_end, contact = dwa.arc_geometry(v, w, 2.0, pts, 0.35)
    ref = sampled_geometry(v, w, 2.0, pts, 0.35)
    np.testing.assert_allclose(clear, ref[:, 0], atol=2e-3)
    np.testing.assert_allclose(d_end, ref[:, 1], atol=1e-9)
    finite = np.isfinite(ref[:, 2])
    assert np.array_equal(np.isfinite(contact), finite)
    np.testing.assert_allclose(contact[finite], ref[finite, 2], atol=2e-3)


def test_dynamic_window_is_the_reachable_set_inside_the_limits():
    lim = limits_array(RobotParams())  # control_dt 0.1 s
    v_lo, v_hi, w_lo, w_hi = command_window(0.1, -2.6, lim)
    assert (v_lo, v_hi) == pytest.approx((0.0, 0.3))
    assert (w_lo, w_hi) == pytest.approx((-2.7, -2.28))
    # A current velocity beyond the limits still gives a window inside them.
    v_lo, v_hi, _, _ = command_window(0.9, 0.0, lim)
    assert v_lo == v_hi == pytest.approx(0.3)
    # The simulator and the planners clip a command into this window.
    assert clip_command(1.0, -5.0, 0.1, -2.6, lim) == (0.3, -2.7)
    assert clip_command(float("nan"), 0.0, 0.1, 0.0, lim) == (0.0, 0.0)


def test_turns_towards_the_plan_when_blocked_ahead():
    """A wall 6 cm ahead of the disc (inside the margin): no forward arc is admissible, so it turns."""
    from local_planner_world import TinyWorld, make_obs
    planner = make_planner("dwa")
    world = TinyWorld(walls=np.array([[0.36, -3.0, 0.36, 3.0]]))
    obs = make_obs(world, [0.0, 0.0, 0.0], [0.0, 0.0], [0.0, 2.0], local_plan=np.array([[0.0, 0.0], [0.0, 2.0]]))
    v, w = planner.compute(obs)
    assert v == 0.0 and w > 0.0


def test_params_file_holds_every_default():
    assert load_planner_params("dwa") == dwa.DWAParams()


@pytest.mark.parametrize("overrides", [
    {"v_samples": 1},
    {"w_samples": 2.5},
    {"sim_time": -1.0},
    {"safety_margin": "wide"},
    {"weight_speed": -0.1},
    {"no_such_key": 1},
])
def test_bad_parameters_raise_config_error(overrides):
    with pytest.raises(ConfigError) as e:
        make_planner("dwa", overrides=overrides)
    assert next(iter(overrides)) in str(e.value)


def test_bad_parameter_file_raises_config_error(tmp_path):
    bad = tmp_path / "dwa.yaml"
    bad.write_text("local_planner:\n  ros__parameters:\n    sim_time: 0.0\n")
    with pytest.raises(ConfigError, match="sim_time"):
        make_planner("dwa", params_path=bad)
