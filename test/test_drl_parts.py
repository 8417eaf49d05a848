"""DRL building blocks: observation, reward terms, curriculum, network, model files."""
import math

import numpy as np
import pytest
import torch

from arena_planners.drl.network import ActorCritic, NetworkConfig, load_model, save_model
from arena_planners.drl.observation import bin_starts, downsample_scan, observation_vector, subgoal_polar
from arena_planners.drl.reward import RewardParams, reward_terms, total
from arena_planners.training.curriculum import Curriculum, CurriculumParams
from arena_sim.errors import ConfigError
from arena_sim.params import from_mapping


# -- observation ---------------------------------------------------------------------------------
def test_downsample_takes_min_per_bin_and_clips_inf():
    scan = np.full(360, np.inf, dtype=np.float32)
    scan[10] = 1.25
    scan[200] = 7.0  # beyond range_max
    scan[359] = np.nan
    out = downsample_scan(scan, 344, 3.5)
    starts = bin_starts(360, 344)
    assert out.shape == (344,) and out.dtype == np.float32
    assert np.all(np.isfinite(out)) and out.max() == pytest.approx(3.5)
    b10 = np.searchsorted(starts, 10, side="right") - 1
    assert out[b10] == pytest.approx(1.25)
    assert np.count_nonzero(out < 3.5) == 1
    # Bins cover every beam once, sizes differ by at most one beam.
    sizes = np.diff(np.append(starts, 360))
    assert sizes.sum() == 360 and set(sizes) <= {1, 2}


def test_downsample_batched_equals_single_and_full_scan_is_clipped_copy():
    rng = np.random.default_rng(1)
    scans = rng.uniform(0.2, 5.0, size=(3, 360)).astype(np.float32)
    batched = downsample_scan(scans, 90, 3.5)
    for i in range(3):
        np.testing.assert_array_equal(batched[i], downsample_scan(scans[i], 90, 3.5))
        np.testing.assert_allclose(batched[i], np.minimum(scans[i], 3.5).reshape(90, 4).min(axis=1))
    np.testing.assert_array_equal(downsample_scan(scans, 360, 3.5), np.minimum(scans, 3.5))


@pytest.mark.parametrize("size", [0, 361, 2.5])
def test_bad_scan_size_is_a_config_error(size):
    with pytest.raises(ConfigError, match="scan_size"):
        downsample_scan(np.ones(360, dtype=np.float32), size, 3.5)


def test_subgoal_polar_in_robot_frame():
    pose = np.array([[1.0, 1.0, math.pi / 2], [1.0, 1.0, math.pi / 2], [0.0, 0.0, math.pi]])
    sub = np.array([[1.0, 3.0], [0.0, 1.0], [1.0, 0.0]])
    dist, ang = subgoal_polar(pose, sub)
    np.testing.assert_allclose(dist, [2.0, 1.0, 1.0])
    np.testing.assert_allclose(ang, [0.0, math.pi / 2, -math.pi], atol=1e-12)  # behind wraps to -pi
    obs = observation_vector(np.full((3, 360), np.inf), pose, sub, 344, 3.5)
    assert obs.shape == (3, 346) and obs.dtype == np.float32
    np.testing.assert_allclose(obs[:, 344], dist, rtol=1e-6)
    np.testing.assert_allclose(obs[:, 345], ang, atol=1e-6)


# -- reward --------------------------------------------------------------------------------------
def test_each_reward_term_on_hand_made_transitions():
    p = RewardParams()
    prev = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    pos = np.array([[0.03, 0.0], [-0.02, 0.0], [0.0, 0.0], [0.03, 0.0], [0.01, 0.0]])
    sub = np.array([[1.0, 0.0]] * 5)
    min_clearance = np.array([2.0, 2.0, 2.0, 0.05, 2.0])  # closest scan hit minus the robot radius
    reached = np.array([False, False, False, False, True])
    collided = np.array([False, False, False, True, False])
    terms = reward_terms(p, prev, pos, sub, min_clearance, reached, collided)
    np.testing.assert_allclose(terms["progress"], [0.25 * 0.03, 0.4 * -0.02, 0.0, 0.25 * 0.03, 0.25 * 0.01])
    np.testing.assert_allclose(terms["move"], [0, 0, -0.01, 0, 0])
    np.testing.assert_allclose(terms["danger"], [0, 0, 0, -0.15, 0])
    np.testing.assert_allclose(terms["collision"], [0, 0, 0, -10.0, 0])
    np.testing.assert_allclose(terms["success"], [0, 0, 0, 0, 15.0])
    np.testing.assert_allclose(terms["time"], [0, 0, 0, 0, 0])  # not in the paper: off by default
    np.testing.assert_allclose(total(terms), sum(terms[k] for k in terms))
    timed = reward_terms(RewardParams(time=-0.005), prev, pos, sub, min_clearance, reached, collided)
    np.testing.assert_allclose(timed["time"], [-0.005] * 5)
    np.testing.assert_allclose(total(timed), total(terms) - 0.005)
    np.testing.assert_allclose(terms["timeout"], [0, 0, 0, 0, 0])  # no time limit reached


def test_timeout_term_applies_only_on_the_step_that_reaches_the_time_limit():
    prev, pos, sub = np.zeros((3, 2)), np.array([[0.03, 0.0]] * 3), np.array([[1.0, 0.0]] * 3)
    args = (prev, pos, sub, np.full(3, 2.0), np.zeros(3, bool), np.zeros(3, bool))
    timed_out = np.array([False, True, False])
    off = reward_terms(RewardParams(), *args, timed_out)
    np.testing.assert_allclose(off["timeout"], [0, 0, 0])  # not in the paper: off by default
    on = reward_terms(RewardParams(timeout=-10.0), *args, timed_out)
    np.testing.assert_allclose(on["timeout"], [0, -10.0, 0])
    np.testing.assert_allclose(total(on), total(off) + np.array([0, -10.0, 0]))


def test_progress_is_measured_against_the_previous_subgoal():
    # The robot moves 0.03 m towards the old subgoal; the new subgoal moved along too, so its
    # distance did not change, but progress still counts against the old one.
    p = RewardParams()
    terms = reward_terms(p, np.array([[0.0, 0.0]]), np.array([[0.03, 0.0]]), np.array([[1.55, 0.0]]),
                         np.array([3.5]), np.array([False]), np.array([False]))
    assert terms["progress"][0] == pytest.approx(0.25 * 0.03)


def test_reward_params_validate():
    with pytest.raises(ConfigError, match="collision"):
        from_mapping(RewardParams, {"collision": 5.0}, "drl_train.yaml")
    with pytest.raises(ConfigError, match="time"):
        from_mapping(RewardParams, {"time": 0.1}, "drl_train.yaml")
    with pytest.raises(ConfigError, match="timeout"):
        from_mapping(RewardParams, {"timeout": 1.0}, "drl_train.yaml")
    with pytest.raises(ConfigError, match="timeout"):
        from_mapping(RewardParams, {"timeout": "high"}, "drl_train.yaml")


# -- curriculum ----------------------------------------------------------------------------------
def test_curriculum_moves_up_and_down_on_a_scripted_success_sequence():
    logs = []
    p = CurriculumParams(stage_obstacles=(0, 5, 10), stage_speeds=(0.0, 0.1, 0.2), stage_boxes=(0, 1, 2), stage_walls=(0, 1, 2),
                         window=10, up_threshold=0.8, down_threshold=0.3)
    c = Curriculum(p, log=logs.append)
    changed = [c.record(True, stage=0, step=i) for i in range(10)]
    assert changed == [False] * 9 + [True] and c.index == 1
    assert c.stage.obstacles == 5 and c.stage.speed == 0.1
    assert not c.record(True, stage=0)  # an episode started at the old stage does not count
    for i in range(10):
        c.record(i < 5, stage=1)  # 50 %: stays
    assert c.index == 1
    for i in range(10):
        c.record(False, stage=1)  # window now 0 % -> down
    assert c.index == 0
    assert [(ch["from"], ch["to"]) for ch in c.changes] == [(0, 1), (1, 0)]
    assert len(logs) == 2 and "stage 0 -> 1" in logs[0] and "stage 1 -> 0" in logs[1]
    # The state round-trips.
    c2 = Curriculum(p)
    c2.load_state_dict(c.state_dict())
    assert c2.index == c.index and list(c2.outcomes) == list(c.outcomes) and c2.changes == c.changes


def test_curriculum_stays_at_the_ends():
    p = CurriculumParams(stage_obstacles=(0, 5), stage_speeds=(0.0, 0.1), stage_boxes=(0, 0), stage_walls=(0, 0), window=4,
                         up_threshold=0.7, down_threshold=0.2)
    c = Curriculum(p)
    for _ in range(8):
        c.record(False)
    assert c.index == 0
    for _ in range(12):
        c.record(True)
    assert c.index == 1


@pytest.mark.parametrize("mapping, key", [
    ({"stage_obstacles": [0, 1], "stage_speeds": [0.0], "stage_boxes": [0, 0], "stage_walls": [0, 0]}, "same non-zero length"),
    ({"start_stage": 20}, "start_stage"),
    ({"up_threshold": 0.4, "down_threshold": 0.5}, "down_threshold"),
    ({"window": 0}, "window"),
])
def test_bad_curriculum_params(mapping, key):
    with pytest.raises(ConfigError, match=key):
        from_mapping(CurriculumParams, mapping, "drl_train.yaml")


# -- network -------------------------------------------------------------------------------------
def _net(seed=0):
    torch.manual_seed(seed)
    return ActorCritic(NetworkConfig(scan_size=36, fc_size=32, memory_size=16))


def test_sequence_equals_step_by_step_with_resets():
    net = _net()
    t, b = 20, 5
    obs = torch.rand(t, b, 38) * 3
    starts = torch.rand(t, b) < 0.15
    h0 = torch.randn(b, 16)
    with torch.no_grad():
        mean, value, h_end = net.sequence(obs, h0, starts)
        h = h0
        for i in range(t):
            m, v, h = net.step(obs[i], h, starts[i])
            torch.testing.assert_close(m, mean[i], rtol=1e-5, atol=1e-6)
            torch.testing.assert_close(v, value[i], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(h, h_end, rtol=1e-5, atol=1e-6)


def test_gru_state_resets_at_episode_start():
    net = _net()
    obs = torch.rand(1, 38)
    with torch.no_grad():
        fresh = net.step(obs, net.initial_state(1), torch.tensor([True]))
        after_history = net.step(obs, torch.randn(1, 16) * 3, torch.tensor([True]))
        no_reset = net.step(obs, torch.randn(1, 16) * 3, torch.tensor([False]))
    torch.testing.assert_close(fresh[0], after_history[0])
    assert not torch.allclose(fresh[0], no_reset[0])


def test_model_file_round_trip_gives_identical_actions(tmp_path):
    net = _net(3)
    with torch.no_grad():
        net.actor_mean.weight.normal_()  # make actions depend visibly on the input
    path = tmp_path / "model.pt"
    save_model(path, net, {"note": "test"})
    loaded, meta = load_model(path)
    assert meta == {"note": "test"} and loaded.config == net.config
    obs = torch.rand(7, 4, 38) * 3
    starts = torch.zeros(7, 4, dtype=torch.bool)
    with torch.no_grad():
        a = net.sequence(obs, net.initial_state(4), starts)
        b = loaded.sequence(obs, loaded.initial_state(4), starts)
    torch.testing.assert_close(a[0], b[0], rtol=0, atol=0)
    torch.testing.assert_close(a[1], b[1], rtol=0, atol=0)


def test_bad_model_files_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_model(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a torch file")
    with pytest.raises(ConfigError, match="not a DRL model file") as err:
        load_model(junk)
    _one_line_of_ours(err)
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    with pytest.raises(ConfigError, match="not a DRL model file") as err:
        load_model(empty)
    _one_line_of_ours(err)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(ConfigError, match="not a DRL model file"):
        load_model(foreign)

    class Evil:  # a pickled object that would run code: refused by weights_only
        def __reduce__(self):
            return (print, ("pwned",))
    evil = tmp_path / "evil.pt"
    torch.save({"format": "arena.drl/1", "x": Evil()}, evil)
    with pytest.raises(ConfigError, match="not a weights-only DRL model") as err:
        load_model(evil)
    _one_line_of_ours(err)
    from arena_planners.drl.network import model_dict
    wrong = model_dict(ActorCritic(NetworkConfig(scan_size=8, fc_size=16, memory_size=8)))
    wrong["config"]["fc_size"] = 32  # the weights are of a 16-wide network
    torch.save(wrong, tmp_path / "wrong.pt")
    with pytest.raises(ConfigError, match=r"does not match the network \(the shape of [\w.]+ differs\)") as err:
        load_model(tmp_path / "wrong.pt")
    _one_line_of_ours(err)
    wrong["config"]["colour"] = "red"
    torch.save(wrong, tmp_path / "unknown.pt")
    with pytest.raises(ConfigError, match="config key 'colour' is unknown"):
        load_model(tmp_path / "unknown.pt")


def _one_line_of_ours(err):
    """One line, whole words of ours: no torch advice, nothing cut off (issue 17)."""
    text = str(err.value)
    assert "\n" not in text and "PyTorch" not in text and "weights_only" not in text and text.rstrip()[-1] in ".)d", text
