"""The deployable ``drl`` local planner: loading, determinism, GRU memory across and between episodes."""
import math

import numpy as np
import pytest
import torch

from arena_planners.base import make_planner
from arena_planners.drl.network import ActorCritic, NetworkConfig, save_model
from arena_planners.drl.planner import DEFAULT_MODEL, DRLPlanner
from arena_sim.errors import ConfigError
from arena_sim.lidar import ANGLE_MIN
from arena_sim.types import Observation, RobotParams


@pytest.fixture()
def model_file(tmp_path):
    torch.manual_seed(7)
    net = ActorCritic(NetworkConfig(scan_size=344, fc_size=64, memory_size=32))
    with torch.no_grad():  # visible dependence on input and memory
        net.actor_mean.weight.normal_(0, 0.5)
        net.actor_mean.bias.zero_()
    path = tmp_path / "model.pt"
    save_model(path, net, {"note": "test"})
    return path


def _observations(n=12, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        scan = rng.uniform(0.4, 5.0, 360).astype(np.float32)
        scan[scan > 3.5] = np.inf
        out.append(Observation(stamp=k * 100_000_000, pose=np.array([1.0 + 0.02 * k, 2.0, 0.3]),
                               velocity=np.zeros(2), scan=scan, angle_min=ANGLE_MIN,
                               angle_increment=2 * math.pi / 360, range_max=3.5, goal=np.array([8.0, 6.0]),
                               subgoal=np.array([2.5, 2.6 + 0.05 * k]), local_plan=np.zeros((2, 2))))
    return out


def test_registered_loads_from_params_and_commands_stay_in_limits(model_file):
    planner = make_planner("drl", overrides={"model_path": str(model_file)})
    assert isinstance(planner, DRLPlanner) and planner.meta == {"note": "test"}
    robot = RobotParams.load()
    for obs in _observations():
        v, w = planner.compute(obs)
        assert 0.0 <= v <= robot.v_max and abs(w) <= robot.w_max


def test_two_loads_of_one_file_act_identically(model_file):
    a = make_planner("drl", overrides={"model_path": str(model_file)})
    b = make_planner("drl", overrides={"model_path": str(model_file)})
    for obs in _observations():
        assert a.compute(obs) == b.compute(obs)


def test_gru_state_is_kept_across_steps_and_cleared_by_reset(model_file):
    planner = make_planner("drl", overrides={"model_path": str(model_file)})
    seq = _observations()
    first = [planner.compute(o) for o in seq]
    # Without a reset the memory of the first episode changes the answers ...
    carried = [planner.compute(o) for o in seq]
    assert carried != first
    # ... after reset() the same episode gives the same answers again.
    planner.reset()
    assert [planner.compute(o) for o in seq] == first
    # The memory matters within an episode: the same observation twice gives different actions.
    planner.reset()
    o = seq[0]
    assert planner.compute(o) != planner.compute(o)


def test_bad_model_parameters_are_config_errors(tmp_path, model_file):
    with pytest.raises(ConfigError, match="not found"):
        make_planner("drl", overrides={"model_path": str(tmp_path / "none.pt")})
    with pytest.raises(ConfigError, match="expects 344"):
        make_planner("drl", overrides={"model_path": str(model_file), "scan_size": 90})
    with pytest.raises(ConfigError, match="num_threads"):
        make_planner("drl", overrides={"model_path": str(model_file), "num_threads": 0})


def test_the_shipped_model_loads_by_default():
    planner = make_planner("drl")  # params/drl.yaml: model_path empty
    assert planner.model_path == DEFAULT_MODEL and DEFAULT_MODEL.stat().st_size < 2_000_000
    assert planner.net.config.scan_size == 344
    v, w = planner.compute(_observations(1)[0])
    assert math.isfinite(v) and math.isfinite(w)
