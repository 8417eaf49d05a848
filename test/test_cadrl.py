"""CADRL: its observation from hand-made obstacle sets, the network, the planner with the shipped
weights, a short training run, bad models and bad obstacle fields."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import yaml

from arena_planners.base import make_planner
from arena_planners.cadrl.network import CadrlConfig, CadrlNetwork
from arena_planners.cadrl.observation import AGENT_SIZE, SELF_SIZE, agent_observation, nearest_clearance, obs_size
from arena_planners.cadrl.planner import DEFAULT_MODEL, CadrlPlanner
from arena_planners.drl.network import load_model, save_model
from arena_planners.drl.train import load_config, train
from arena_sim.errors import ConfigError
from arena_sim.types import Observation, RobotParams

R = 0.113


def agents_of(obs: np.ndarray, k: int) -> np.ndarray:
    return obs[SELF_SIZE + 1:].reshape(k, AGENT_SIZE)


def test_agents_in_the_robot_frame_sorted_farthest_first_padded_in_front():
    # The robot at the origin facing +y: map +y is its x (ahead), map +x its -y (right).
    pose, vel, subgoal = np.array([0.0, 0.0, math.pi / 2]), np.array([0.2, -0.1]), np.array([0.0, 2.0])
    obstacles = np.array([[1.0, 0.0, 0.1, 0.0, 0.3],     # right, 1 m, moving to map +x (its right)
                          [0.0, 3.0, 0.0, -0.2, 0.25],   # ahead, 3 m, coming at it
                          [5.0, 5.0, 0.0, 0.0, 0.3]])    # 7.1 m: beyond the sensing range
    obs = agent_observation(pose, vel, subgoal, obstacles, 3, R, 4, 6.0)
    assert obs.shape == (obs_size(4),) and obs.dtype == np.float32
    np.testing.assert_allclose(obs[:SELF_SIZE + 1], [2.0, 0.0, 0.2, -0.1, R, 2.0], atol=1e-6)
    a = agents_of(obs, 4)
    np.testing.assert_array_equal(a[:2], 0.0)  # two empty slots first
    np.testing.assert_allclose(a[2], [3.0, 0.0, -0.2, 0.0, 0.25, 3.0, 0.25 + R], atol=1e-6)  # farther
    np.testing.assert_allclose(a[3], [0.0, -1.0, 0.0, -0.1, 0.3, 1.0, 0.3 + R], atol=1e-6)  # closest last
    assert nearest_clearance(obs, 4) == pytest.approx(1.0 - 0.3 - R, abs=1e-6)


def test_only_the_first_n_rows_count_the_closest_k_are_kept_and_nan_rows_are_left_out():
    pose, vel, sub = np.zeros(3), np.zeros(2), np.array([1.0, 0.0])
    rows = np.array([[d, 0.0, 0.0, 0.0, 0.2] for d in (4.0, 1.0, 3.0, 2.0)] + [[0.5, 0.0, 0.0, 0.0, 0.2]])
    obs = agent_observation(pose, vel, sub, rows, 4, R, 2, 6.0)  # the fifth row is padding of the caller
    assert obs[SELF_SIZE] == 2 and agents_of(obs, 2)[:, 0].tolist() == [2.0, 1.0]
    bad = rows.copy()
    bad[1, 2] = np.nan  # the 1 m agent's velocity is unknown
    obs = agent_observation(pose, vel, sub, bad, 4, R, 2, 6.0)
    assert np.isfinite(obs).all() and agents_of(obs, 2)[:, 0].tolist() == [3.0, 2.0]
    none = agent_observation(pose, vel, sub, np.zeros((0, 5)), 0, R, 3, 6.0)
    assert none[SELF_SIZE] == 0 and not none[SELF_SIZE + 1:].any() and nearest_clearance(none, 3) == np.inf
    # Batched: leading dimensions pass through, per-world counts apply.
    batch = agent_observation(np.zeros((2, 3)), np.zeros((2, 2)), np.ones((2, 2)), np.stack([rows, rows]),
                              np.array([1, 4]), R, 2, 6.0)
    assert batch.shape == (2, obs_size(2)) and batch[:, SELF_SIZE].tolist() == [1, 2]


def test_network_step_equals_sequence_and_empty_slots_do_not_matter():
    torch.manual_seed(0)
    net = CadrlNetwork(CadrlConfig(max_agents=3, agent_size=8, fc_size=16))
    obs = torch.from_numpy(np.stack([
        agent_observation(np.zeros(3), np.zeros(2), np.array([2.0, 1.0]), np.array([[1.0, 1.0, 0.1, 0.0, 0.3]]), 1,
                          R, 3, 6.0),
        agent_observation(np.zeros(3), np.zeros(2), np.array([2.0, 1.0]), np.zeros((0, 5)), 0, R, 3, 6.0)]))
    h = net.initial_state(2)
    mean, value, h2 = net.step(obs, h, torch.zeros(2, dtype=torch.bool))
    m2, v2, _ = net.sequence(obs.unsqueeze(0), h, torch.zeros(1, 2, dtype=torch.bool))
    torch.testing.assert_close(mean, m2[0])
    torch.testing.assert_close(value, v2[0])
    assert torch.equal(h2, h)  # no memory across steps
    # Garbage in an empty slot is ignored (the count says which slots are agents).
    noisy = obs.clone()
    noisy[1, SELF_SIZE + 1:SELF_SIZE + 1 + AGENT_SIZE] = 5.0
    torch.testing.assert_close(net.step(noisy, h, torch.zeros(2, dtype=torch.bool))[0], mean)


def _observation(pose, goal, obstacles):
    return Observation(stamp=0, pose=np.asarray(pose, float), velocity=np.zeros(2), scan=np.full(360, np.inf),
                       angle_min=-math.pi, angle_increment=2 * math.pi / 360, range_max=3.5,
                       goal=np.asarray(goal, float), obstacles=np.asarray(obstacles, float).reshape(-1, 5))


def test_the_shipped_model_loads_and_its_commands_stay_in_the_limits():
    robot = RobotParams.load()
    planner = make_planner("cadrl", robot)
    assert isinstance(planner, CadrlPlanner) and planner.needs_obstacles and planner.model_path == DEFAULT_MODEL
    v, w = planner.compute(_observation([1.0, 1.0, 0.0], [4.0, 1.0], [[2.5, 1.2, -0.2, 0.0, 0.3]]))
    assert 0.0 <= v <= robot.v_max and abs(w) <= robot.w_max
    # A NaN obstacle field neither raises nor reaches the command.
    v2, w2 = planner.compute(_observation([1.0, 1.0, 0.0], [4.0, 1.0], [[2.5, 1.2, -0.2, 0.0, 0.3],
                                                                      [np.nan, 1.0, 0.0, 0.0, 0.3]]))
    assert (v2, w2) == (v, w)


def test_the_shipped_model_reaches_the_goal_on_empty_with_5_obstacles():
    from arena_eval.cell import CellRunner, CellSpec
    runner = CellRunner(CellSpec(planner="cadrl", map="empty", obstacles=5, speed=0.2, seed=11))
    recs = [runner.run(k) for k in range(3)]
    assert sum(r.success for r in recs) >= 2, [(r.reason, r.collisions) for r in recs]


def test_bad_models_are_one_line_config_errors(tmp_path):
    robot = RobotParams.load()
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"\x00not a torch file")
    with pytest.raises(ConfigError, match="not a CADRL model file"):
        CadrlPlanner(robot, CadrlPlanner.Params(model_path=str(corrupt)))
    # Weights of another shape than the config in the file says.
    net = CadrlNetwork(CadrlConfig(agent_size=16))
    save_model(tmp_path / "m.pt", net)
    data = torch.load(tmp_path / "m.pt", weights_only=True)
    data["config"]["agent_size"] = 32
    torch.save(data, tmp_path / "shape.pt")
    with pytest.raises(ConfigError, match="does not match the network"):
        CadrlPlanner(robot, CadrlPlanner.Params(model_path=str(tmp_path / "shape.pt")))
    # The ARENA model is no CADRL model, and the other way round.
    from arena_planners.drl.planner import DEFAULT_MODEL as ARENA_MODEL
    with pytest.raises(ConfigError, match="not a CADRL model file .* it is a DRL model"):
        CadrlPlanner(robot, CadrlPlanner.Params(model_path=str(ARENA_MODEL)))
    with pytest.raises(ConfigError, match="it is a CADRL model"):
        load_model(DEFAULT_MODEL)
    with pytest.raises(ConfigError, match="CADRL model file not found"):
        CadrlPlanner(robot, CadrlPlanner.Params(model_path=str(tmp_path / "missing.pt")))


# The easiest stage: an empty 5 m room, one slow agent, the goal 0.8-2 m away and given directly.
EASY = {
    "train": {"network": "cadrl", "seed": 1, "checkpoint_every": 1000, "plot_every": 1000, "network_fc_size": 64,
              "network_memory_size": 16},
    "ppo": {"num_worlds": 16, "rollout_steps": 32, "minibatch_size": 128, "sequence_length": 16, "update_epochs": 4,
            "learning_rate": 0.001, "total_steps": 25600},
    "env": {"observation": "agents", "max_agents": 4, "subgoal": "goal", "timeout_s": 15.0, "goal_distance_min": 0.8,
            "goal_distance_max": 2.0},
    "curriculum": {"stage_obstacles": [1], "stage_speeds": [0.1], "stage_boxes": [0], "stage_walls": [0], "window": 50},
    "worlds": {"size": 5.0, "walls_max": 0},
}


def _write(tmp_path, sections, name):
    path = tmp_path / name
    path.write_text(yaml.safe_dump({k: {"ros__parameters": v} for k, v in sections.items()}))
    return path


def test_a_short_run_learns_the_easiest_stage(tmp_path):
    # Three seeds averaged, and far above an untrained policy, as for ARENA: a seeded run is exact
    # on one CPU but not across CPU models. Measured on the development machine: learning rate 0
    # gives 0.08, 0.06, 0.02 (mean 0.05); trained, 0.94, 0.80, 0.90 (mean 0.88).
    finals = []
    for seed in (1, 2, 3):
        sections = {**EASY, "train": {**EASY["train"], "seed": seed}}
        last = train(load_config(_write(tmp_path, sections, f"c{seed}.yaml")), tmp_path / f"r{seed}", progress=False)
        finals.append(last["rolling_success"])
    assert sum(finals) / 3 >= 0.4, finals
    net, meta = load_model(tmp_path / "r1" / "model.pt", expect=CadrlNetwork.FORMAT)
    assert net.config.max_agents == 4 and "scan_size" not in meta


def test_network_and_observation_must_agree_in_the_config(tmp_path):
    sections = {**EASY, "env": {**EASY["env"], "observation": "scan"}}
    with pytest.raises(ConfigError, match="train.network cadrl reads env.observation agents, not scan"):
        load_config(_write(tmp_path, sections, "bad.yaml"))
