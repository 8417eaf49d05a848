"""Training: a short seeded run learns the easiest stage; checkpoints resume exactly; CLI errors."""
import csv
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml

from arena_planners.drl.network import load_model
from arena_planners.drl.train import load_config, train
from arena_sim.errors import ConfigError

# The easiest stage: an empty 5 m room, no obstacles, the goal 0.8-2 m away and given directly.
# Small network and minibatches so it learns within a test's time; the paper's gamma 0.9.
EASY = {
    "train": {"seed": 1, "checkpoint_every": 1000, "plot_every": 1000, "network_fc_size": 64, "network_memory_size": 32},
    "ppo": {"num_worlds": 16, "rollout_steps": 32, "minibatch_size": 128, "sequence_length": 16, "update_epochs": 4,
            "learning_rate": 0.001, "total_steps": 25600},
    "env": {"scan_size": 36, "subgoal": "goal", "timeout_s": 15.0, "goal_distance_min": 0.8, "goal_distance_max": 2.0},
    "curriculum": {"stage_obstacles": [0], "stage_speeds": [0.0], "stage_boxes": [0], "stage_walls": [0], "window": 50},
    "worlds": {"size": 5.0, "walls_max": 0},
}
TINY = {
    "train": {"seed": 3, "checkpoint_every": 2, "plot_every": 1, "network_fc_size": 16, "network_memory_size": 8},
    "ppo": {"num_worlds": 4, "rollout_steps": 16, "minibatch_size": 32, "sequence_length": 8, "update_epochs": 2,
            "total_steps": 4 * 64},
    "env": {"scan_size": 18, "timeout_s": 2.0},
    "curriculum": {"stage_obstacles": [0, 2], "stage_speeds": [0.0, 0.2], "stage_boxes": [0, 1], "stage_walls": [0, 2],
                   "window": 2, "up_threshold": 0.4, "down_threshold": 0.1},
    "worlds": {"size": 6.0},
}


def _write(tmp_path: Path, sections: dict, name="cfg.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump({k: {"ros__parameters": v} for k, v in sections.items()}))
    return path


def _rows(out: Path):
    with open(out / "progress.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_short_seeded_run_learns_the_easiest_stage(tmp_path):
    # A seeded run is exact on one CPU but not across CPU models (float order in BLAS kernels):
    # seed 1 ended at 0.86 on one Xeon and 0.5 on an EPYC. So the test averages three seeds and
    # asks for far more than an untrained policy reaches (learning rate 0: 0.1 on the same stage;
    # trained, seeds 1-3: 0.86, 0.94, 0.78 on that Xeon).
    finals = []
    for seed in (1, 2, 3):
        sections = {**EASY, "train": {**EASY["train"], "seed": seed}}
        out = tmp_path / f"run{seed}"
        last = train(load_config(_write(tmp_path, sections, f"cfg{seed}.yaml")), out, progress=False)
        assert last["env_steps"] == 25600
        finals.append(last["rolling_success"])  # success over the last 50 episodes (the curriculum's window)
    assert sum(finals) / len(finals) >= 0.4, finals
    out = tmp_path / "run1"
    for name in ("config.yaml", "progress.csv", "learning_curve.png", "model.pt", "curriculum.log"):
        assert (out / name).is_file(), name
    net, meta = load_model(out / "model.pt")
    assert meta["env_steps"] == 25600 and net.config.scan_size == 36


def test_resume_continues_exactly_and_a_seed_reproduces(tmp_path):
    cfg_path = _write(tmp_path, TINY)
    full = tmp_path / "full"
    train(load_config(cfg_path), full, progress=False)
    # The same run, interrupted after its first checkpoint (2 updates), then resumed.
    part = tmp_path / "part"
    train(load_config(cfg_path, {"ppo": {"total_steps": 2 * 64}}), part, progress=False)
    assert len(_rows(part)) == 2
    train(load_config(part / "config.yaml", {"ppo": {"total_steps": 4 * 64}}), part, resume=True, progress=False)
    timing = {"time_s", "env_steps_per_s", "env_time_s", "update_time_s"}
    a = [{k: v for k, v in r.items() if k not in timing} for r in _rows(full)]
    b = [{k: v for k, v in r.items() if k not in timing} for r in _rows(part)]
    assert len(a) == 4 and a == b
    sa = torch.load(full / "model.pt", weights_only=True)["state_dict"]
    sb = torch.load(part / "model.pt", weights_only=True)["state_dict"]
    assert all(torch.equal(sa[k], sb[k]) for k in sa)


def test_config_errors_name_file_section_and_key(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown section 'optimizer'"):
        load_config(_write(tmp_path, {"optimizer": {}}))
    with pytest.raises(ConfigError, match=r"\[ppo\].*'gamma'"):
        load_config(_write(tmp_path, {"ppo": {"gamma": 1.5}}))
    with pytest.raises(ConfigError, match=r"minibatch_size"):
        load_config(_write(tmp_path, {"ppo": {"num_worlds": 4, "rollout_steps": 16, "minibatch_size": 48}}))
    with pytest.raises(ConfigError, match=r"\[env\].*'subgoal'"):
        load_config(_write(tmp_path, {"env": {"subgoal": "path"}}))


def test_cli_reports_errors_in_one_line(tmp_path):
    def run(*args):
        return subprocess.run([sys.executable, "-m", "arena_planners.drl.train", *args], capture_output=True, text=True,
                              timeout=120)
    r = run("--config", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "not found" in r.stderr
    r = run("--out", str(tmp_path / "none"), "--resume")
    assert r.returncode == 2 and "no config of the run to resume" in r.stderr
    r = run("--out", str(tmp_path / "o"), "--set", "ppo.gamma=[1")
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "the value is not YAML" in r.stderr


def test_resume_with_a_changed_parameter_logs_the_change(tmp_path):
    cfg_path = _write(tmp_path, TINY)
    out = tmp_path / "run"
    train(load_config(cfg_path, {"ppo": {"total_steps": 2 * 64}}), out, progress=False)
    cfg = load_config(out / "config.yaml", {"ppo": {"total_steps": 3 * 64, "learning_rate": 1e-4}})
    train(cfg, out, resume=True, progress=False)
    # total_steps is logged too: with anneal_lr it changes the learning-rate schedule.
    assert (out / "changes.log").read_text().strip() == \
        "from update 2 (128 env steps): ppo.learning_rate: 0.00025 -> 0.0001; ppo.total_steps: 128 -> 192"
    assert load_config(out / "config.yaml").ppo.learning_rate == 1e-4
    assert [r["lr"] for r in _rows(out)] == ["0.00025", "0.00025", "0.0001"]


def test_a_second_process_cannot_train_into_a_run_in_use(tmp_path):
    from arena_planners.drl.train import hold_run_lock

    cfg_path = _write(tmp_path, TINY)
    out = tmp_path / "run"
    train(load_config(cfg_path, {"ppo": {"total_steps": 2 * 64}}), out, progress=False)
    held = hold_run_lock(out)  # as if another trainer were running
    try:
        with pytest.raises(ConfigError, match="another process is training into this folder"):
            train(load_config(out / "config.yaml", {"ppo": {"total_steps": 3 * 64}}), out, resume=True, progress=False)
    finally:
        held.close()
    train(load_config(out / "config.yaml", {"ppo": {"total_steps": 3 * 64}}), out, resume=True, progress=False)
    assert [r["update"] for r in _rows(out)] == ["1", "2", "3"]


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_ctrl_c_or_sigterm_ends_without_a_traceback_and_the_run_resumes(tmp_path, sig):
    import signal
    import time

    cfg_path = _write(tmp_path, dict(TINY, ppo=dict(TINY["ppo"], total_steps=10**7)))
    out = tmp_path / "run"
    # Started as a background job of a non-interactive shell is: with SIGINT ignored.
    p = subprocess.Popen([sys.executable, "-m", "arena_planners.drl.train", "--config", str(cfg_path), "--out", str(out),
                          "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        deadline = time.monotonic() + 240
        while not (out / "checkpoint.pt").is_file() and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.2)
        assert (out / "checkpoint.pt").is_file(), p.stderr.read() if p.poll() is not None else "no checkpoint"
        p.send_signal(getattr(signal, sig))
        _, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 130 and "Traceback" not in err and "--resume" in err
    done = len(_rows(out))
    train(load_config(out / "config.yaml", {"ppo": {"total_steps": (done + 2) * 64}}), out, resume=True, progress=False)
    assert len(_rows(out)) >= done


def test_init_from_starts_a_new_run_from_a_model_and_snapshots_are_kept(tmp_path):
    cfg_path = _write(tmp_path, TINY)
    base = tmp_path / "base"
    train(load_config(cfg_path, {"ppo": {"total_steps": 2 * 64}}), base, progress=False)
    # Fine-tuning with zero updates' worth of learning rate keeps the base weights exactly.
    tuned = tmp_path / "tuned"
    cfg = load_config(cfg_path, {"train": {"init_from": str(base / "model.pt"), "snapshot_every": 1, "seed": 7},
                                 "ppo": {"total_steps": 2 * 64, "learning_rate": 0.0}})
    train(cfg, tuned, progress=False)
    sa = torch.load(base / "model.pt", weights_only=True)["state_dict"]
    sb = torch.load(tuned / "model.pt", weights_only=True)["state_dict"]
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert sorted(p.name for p in (tuned / "snapshots").iterdir()) == ["model_000001.pt", "model_000002.pt"]
    assert load_model(tuned / "snapshots" / "model_000001.pt")[1]["updates"] == 1
    assert load_config(tuned / "config.yaml").train.init_from == str(base / "model.pt")
    # With a learning rate it moves away from them.
    moved = tmp_path / "moved"
    train(load_config(cfg_path, {"train": {"init_from": str(base / "model.pt")}, "ppo": {"total_steps": 64}}), moved,
          progress=False)
    sc = torch.load(moved / "model.pt", weights_only=True)["state_dict"]
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)
    # The run's last update is kept as a snapshot even off the snapshot period.
    ends = tmp_path / "ends"
    train(load_config(cfg_path, {"train": {"snapshot_every": 2}, "ppo": {"total_steps": 3 * 64}}), ends, progress=False)
    assert sorted(p.name for p in (ends / "snapshots").iterdir()) == ["model_000002.pt", "model_000003.pt"]
    se = torch.load(ends / "snapshots" / "model_000003.pt", weights_only=True)["state_dict"]
    sm = torch.load(ends / "model.pt", weights_only=True)["state_dict"]
    assert all(torch.equal(se[k], sm[k]) for k in se)


def test_init_from_a_missing_or_mismatched_model_is_a_clear_error(tmp_path):
    cfg_path = _write(tmp_path, TINY)
    with pytest.raises(ConfigError, match="not found"):
        train(load_config(cfg_path, {"train": {"init_from": str(tmp_path / "none.pt")}}), tmp_path / "a", progress=False)
    base = tmp_path / "base"
    train(load_config(cfg_path, {"ppo": {"total_steps": 64}}), base, progress=False)
    wider = {"train": {"init_from": str(base / "model.pt"), "network_fc_size": 32}}
    with pytest.raises(ConfigError, match="init_from.*differs"):
        train(load_config(cfg_path, wider), tmp_path / "b", progress=False)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()  # nothing written for a bad model


def test_init_from_takes_the_models_log_std_whatever_the_starting_value(tmp_path):
    cfg_path = _write(tmp_path, TINY)
    base = tmp_path / "base"
    train(load_config(cfg_path, {"ppo": {"total_steps": 64}}), base, progress=False)
    src, _ = load_model(base / "model.pt")
    other = {"train": {"init_from": str(base / "model.pt"), "network_log_std_init": -2.0}, "ppo": {"total_steps": 64,
             "learning_rate": 1e-9}}
    train(load_config(cfg_path, other), tmp_path / "tuned", progress=False)
    tuned, _ = load_model(tmp_path / "tuned" / "model.pt")
    torch.testing.assert_close(tuned.actor_log_std, src.actor_log_std, atol=1e-6, rtol=0)  # not -2


def test_resume_of_a_run_whose_config_lacks_a_newer_key_logs_no_change(tmp_path):
    cfg_path = _write(tmp_path, TINY)
    out = tmp_path / "run"
    train(load_config(cfg_path, {"ppo": {"total_steps": 2 * 64}}), out, progress=False)
    # As if the run were made before the trainer knew worlds.corridor_probability and reward.time.
    data = yaml.safe_load((out / "config.yaml").read_text())
    del data["worlds"]["ros__parameters"]["corridor_probability"], data["reward"]["ros__parameters"]["time"]
    (out / "config.yaml").write_text(yaml.safe_dump(data))
    train(load_config(out / "config.yaml"), out, resume=True, progress=False)
    assert not (out / "changes.log").exists()
    # A real change of such a key is still logged, from its default.
    train(load_config(out / "config.yaml", {"ppo": {"total_steps": 3 * 64}, "reward": {"time": -0.01}}), out,
          resume=True, progress=False)
    assert (out / "changes.log").read_text().strip().endswith("ppo.total_steps: 128 -> 192; reward.time: 0.0 -> -0.01")
