"""Train a learned planner: ``python -m arena_planners.drl.train --config params/drl_train.yaml --out runs/NAME``.

``train.network`` picks it: ``arena`` (ARENA, on the scan; params/drl_train.yaml) or ``cadrl``
(CADRL, on the other agents; params/cadrl_train.yaml). Both use the same environment, PPO,
curriculum and worlds; only the observation, the network and the reward's values differ.

Writes into ``--out``: ``config.yaml`` (every value used), ``progress.csv`` (one row per PPO update:
reward, success, collision and timeout rates, curriculum stage, env-steps/s, losses),
``learning_curve.png``, ``curriculum.log`` (every stage change), ``checkpoint.pt`` (weights,
optimiser, random-generator and curriculum state, every ``checkpoint_every`` updates) and
``model.pt`` (the policy alone, what the ``drl`` or ``cadrl`` planner loads), and ``changes.log`` when a
resume changed parameters (``--set section.key=value``).

Exact resume: every ``checkpoint_every`` updates all worlds restart with episode seeds derived
from (seed, update), and the checkpoint is taken right before that restart. So a run resumed with
``--resume`` from its last checkpoint continues exactly as the uninterrupted run, and a fixed
``--seed`` reproduces a run (torch with a fixed thread count).
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
import yaml

from arena_planners.drl.network import ActorCritic, NetworkConfig, load_model, model_dict, save_model
from arena_planners.drl.ppo import PPO, PPOParams
from arena_planners.drl.reward import RewardParams
from arena_planners.training.curriculum import Curriculum, CurriculumParams
from arena_planners.training.worlds import WorldParams
from arena_sim.errors import ArenaError, ConfigError, is_interrupt, one_line
from arena_sim.params import PARAMS_DIR, from_mapping, param, parse_scalar, read_yaml, to_mapping
from arena_sim.types import RobotParams

DEFAULT_CONFIG = PARAMS_DIR / "drl_train.yaml"
CHECKPOINT_FORMAT = "arena.drl.checkpoint/1"


@dataclass(frozen=True)
class TrainParams:
    seed: int = param(0, 0, 2**31 - 1, help="seed of everything random in the run")
    checkpoint_every: int = param(20, 1, 10**6, help="PPO updates between checkpoints (and world restarts)")
    torch_threads: int = param(1, 1, 256, help="torch.set_num_threads (fixed, for reproducible numbers)")
    plot_every: int = param(20, 1, 10**6, help="PPO updates between learning-curve redraws")
    network: str = param("arena", choices=("arena", "cadrl"),
                         help="arena: ARENA's FC + GRU network on the scan (env.observation scan); cadrl: "
                              "CADRL's agent reader (env.observation agents)")
    network_fc_size: int = param(128, 8, 4096, help="width of the two fully connected layers")
    network_memory_size: int = param(64, 4, 4096, help="GRU hidden size (cadrl: of the agent reader)")
    network_log_std_init: float = param(-0.5, -10.0, 2.0, help="initial log std of the normalised action")
    snapshot_every: int = param(0, 0, 10**6, help="PPO updates between kept copies of the policy "
                                "(snapshots/model_UPDATE.pt, and the run's last update; to pick the best one afterwards); 0: none")
    init_from: str = param("", help="model file (model.pt or a checkpoint) whose weights start a new run "
                           "(fine-tuning); the network sizes must match; empty: random weights")


SECTIONS = {"train": TrainParams, "ppo": PPOParams, "reward": RewardParams, "curriculum": CurriculumParams,
            "worlds": WorldParams}


@dataclass(frozen=True)
class TrainConfig:
    train: TrainParams
    ppo: PPOParams
    env: "object"  # arena_planners.training.env.EnvParams
    reward: RewardParams
    curriculum: CurriculumParams
    worlds: WorldParams

    def to_yaml(self) -> str:
        data = {name: {"ros__parameters": to_mapping(getattr(self, name))} for name in
                ("train", "ppo", "env", "reward", "curriculum", "worlds")}
        return yaml.safe_dump(data, sort_keys=False)


def default_config() -> TrainConfig:
    """Every section at its dataclass defaults."""
    from arena_planners.training.env import EnvParams
    return TrainConfig(**{name: cls() for name, cls in dict(SECTIONS, env=EnvParams).items()})


def load_config(path: str | Path, overrides: dict[str, dict] | None = None) -> TrainConfig:
    """Read a training config (ROS-style sections ``train``, ``ppo``, ``env``, ``reward``,
    ``curriculum``, ``worlds``; a missing section takes its defaults). ConfigError names the file,
    the section and the key on bad input."""
    from arena_planners.training.env import EnvParams

    sections = dict(SECTIONS, env=EnvParams)
    data = read_yaml(path, "training config")
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected sections {', '.join(sections)}")
    unknown = sorted(set(data) - set(sections))
    if unknown:
        raise ConfigError(f"{path}: unknown section '{unknown[0]}' (allowed: {', '.join(sections)})")
    built = {}
    for name, cls in sections.items():
        sec = data.get(name, {"ros__parameters": {}})
        if not isinstance(sec, dict) or not isinstance(sec.get("ros__parameters"), dict):
            raise ConfigError(f"{path}: section '{name}' must contain a 'ros__parameters' mapping")
        mapping = dict(sec["ros__parameters"])
        mapping.update((overrides or {}).get(name, {}))
        built[name] = from_mapping(cls, mapping, f"{path} [{name}]")
    want = {"arena": "scan", "cadrl": "agents"}[built["train"].network]
    if built["env"].observation != want:
        raise ConfigError(f"{path}: train.network {built['train'].network} reads env.observation {want}, "
                          f"not {built['env'].observation}")
    return TrainConfig(**built)


# -- bookkeeping of finished episodes --------------------------------------------------------------
class EpisodeStats:
    """Per-world running returns; finished episodes of the current update; feeds the curriculum."""

    def __init__(self, n: int, curriculum: Curriculum, reasons: dict[str, int]):
        self.ret = np.zeros(n)
        self.len = np.zeros(n, dtype=np.int64)
        self.curriculum = curriculum
        self.codes = reasons
        self.clear()

    def clear(self):
        self.finished: list[tuple[float, int, int]] = []  # (return, length, reason code)

    def reset_worlds(self):
        self.ret[:] = 0.0
        self.len[:] = 0

    def on_step(self, reward, term, trunc, info, step: int = 0):
        self.ret += reward
        self.len += 1
        done = np.flatnonzero(term | trunc)
        for i in done:
            code = int(info["reason"][i])
            self.finished.append((float(self.ret[i]), int(self.len[i]), code))
            self.curriculum.record(code == self.codes["goal"], stage=int(info["episode_stage"][i]), step=step)
        self.ret[done] = 0.0
        self.len[done] = 0

    def summary(self) -> dict:
        f = self.finished
        if not f:
            return {"episodes": 0, "reward": float("nan"), "success": float("nan"), "collision": float("nan"),
                    "timeout": float("nan"), "episode_length": float("nan")}
        codes = np.array([c for _, _, c in f])
        return {"episodes": len(f), "reward": float(np.mean([r for r, _, _ in f])),
                "success": float(np.mean(codes == self.codes["goal"])),
                "collision": float(np.mean(codes == self.codes["collision"])),
                "timeout": float(np.mean(codes == self.codes["timeout"])),
                "episode_length": float(np.mean([n for _, n, _ in f]))}


CSV_FIELDS = ["update", "env_steps", "time_s", "env_steps_per_s", "env_time_s", "update_time_s", "stage", "episodes", "reward", "success",
              "collision", "timeout", "episode_length", "rolling_success", "pg_loss", "v_loss", "entropy",
              "approx_kl", "clipfrac", "explained_variance", "action_std_v", "action_std_w", "lr"]


def _fmt(v):
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    return v


def plot_learning_curve(csv_path: Path, png_path: Path, title: str = "ARENA PPO+GRU training") -> None:
    """Success, collision and timeout rates, mean episode reward and curriculum stage over env steps."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    steps = np.array([float(r["env_steps"]) for r in rows]) / 1e6
    def col(k):
        return np.array([float(r[k]) for r in rows])
    def smooth(y, k=10):
        y = np.where(np.isnan(y), np.nanmean(y) if np.isfinite(y).any() else 0.0, y)
        k = max(1, min(k, len(y)))
        return np.convolve(y, np.ones(k) / k, mode="valid"), steps[k - 1:]
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for key, color in (("success", "tab:green"), ("collision", "tab:red"), ("timeout", "tab:orange")):
        y, x = smooth(col(key))
        axes[0].plot(x, y, color=color, label=key)
    axes[0].set_ylabel("episode outcome rate")
    axes[0].set_ylim(-0.02, 1.02)
    axes[0].legend(loc="center right")
    y, x = smooth(col("reward"))
    axes[1].plot(x, y, color="tab:blue")
    axes[1].set_ylabel("mean episode reward")
    axes[2].step(steps, col("stage"), where="post", color="tab:purple")
    axes[2].set_ylabel("curriculum stage")
    axes[2].set_xlabel("environment steps [millions]")
    hours = float(rows[-1]["time_s"]) / 3600
    fig.suptitle(f"{title} ({float(rows[-1]['env_steps']) / 1e6:.1f} M steps, {hours:.2f} h)")
    fig.tight_layout()
    fig.savefig(png_path, dpi=90)
    plt.close(fig)


# -- the run ---------------------------------------------------------------------------------------
def network_config(cfg: TrainConfig, robot: RobotParams):
    """The config of this run's network: ARENA's ``NetworkConfig`` or CADRL's ``CadrlConfig``."""
    t = cfg.train
    if t.network == "cadrl":
        from arena_planners.cadrl.network import CadrlConfig
        return CadrlConfig(max_agents=cfg.env.max_agents, sense_range=cfg.env.sense_range,
                           agent_size=t.network_memory_size, fc_size=t.network_fc_size,
                           log_std_init=t.network_log_std_init)
    return NetworkConfig(scan_size=cfg.env.scan_size, range_max=robot.lidar_range_max,
                         fc_size=t.network_fc_size, memory_size=t.network_memory_size,
                         log_std_init=t.network_log_std_init)


def network_class(cfg: TrainConfig) -> type:
    """ARENA's ``ActorCritic`` or CADRL's ``CadrlNetwork`` (its ``FORMAT`` names its model files)."""
    if cfg.train.network == "cadrl":
        from arena_planners.cadrl.network import CadrlNetwork
        return CadrlNetwork
    return ActorCritic


def build_network(cfg: TrainConfig, robot: RobotParams):
    return network_class(cfg)(network_config(cfg, robot))


def load_init_model(cfg: TrainConfig, robot: RobotParams) -> tuple[ActorCritic, dict]:
    """The model ``train.init_from`` names, checked against this run's network (fine-tuning a
    trained policy on new worlds). Its log std is one of its weights, so only the starting
    value ``network_log_std_init`` may differ."""
    path = cfg.train.init_from
    want = network_config(cfg, robot)
    src, meta = load_model(Path(path).expanduser(), expect=network_class(cfg).FORMAT)
    if replace(src.config, log_std_init=want.log_std_init) != want:
        raise ConfigError(f"train.init_from {path}: its network {src.config} differs from this run's {want}")
    return src, meta


def episode_seed(seed: int, update: int) -> np.random.SeedSequence:
    return np.random.SeedSequence([int(seed), int(update)])


STOP = threading.Event()  # set by stop_on_signals' handler


def _check_stop() -> None:
    if STOP.is_set():
        raise KeyboardInterrupt


def hold_run_lock(out: Path):
    """Lock ``out`` for this process (``out/train.lock``, released when the process ends or the
    file is closed); ConfigError if another process is training into it. Two writers would
    interleave progress.csv rows and overwrite each other's checkpoints."""
    import fcntl

    out.mkdir(parents=True, exist_ok=True)
    f = open(out / "train.lock", "a+")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise ConfigError(f"{out}: another process is training into this folder (train.lock is held); "
                          "stop it first or choose another --out") from None
    return f


def train(cfg: TrainConfig, out: Path, resume: bool = False, progress: bool = True, log=print) -> dict:
    """Run (or resume) a training run into ``out``. Returns the last CSV row as a dict."""
    out = Path(out)
    # A bad init_from model is reported before anything is written (no empty run folder is left).
    robot = RobotParams.load()
    init = load_init_model(cfg, robot) if cfg.train.init_from and not resume else None
    lock = hold_run_lock(out) if (resume or not (out / "progress.csv").exists()) else None
    try:
        return _train(cfg, out, resume, progress, log, robot, init)
    finally:
        if lock is not None:
            lock.close()


def _train(cfg: TrainConfig, out: Path, resume: bool, progress: bool, log, robot: RobotParams, init=None) -> dict:
    """The training loop, in CleanRL's order: (re)start the worlds at a checkpoint boundary,
    collect a rollout, update, log a CSV row, save. Set-up, resume, logging and saving are the
    helpers below."""
    from arena_planners.training.env import REASONS, ArenaVectorEnv

    torch.set_num_threads(cfg.train.torch_threads)
    csv_path = out / "progress.csv"
    _check_run_folder(out, resume)
    torch.manual_seed(cfg.train.seed)
    net = build_network(cfg, robot)
    if init is not None:
        src, meta = init
        net.load_state_dict(src.state_dict())
        log(f"starting from the weights of {cfg.train.init_from} ({meta.get('env_steps', '?')} env steps of training)")
    ppo = PPO(cfg.ppo, net, seed=cfg.train.seed)
    log_file = open(out / "curriculum.log", "a", encoding="utf-8")
    say = [log]  # the progress bar's write once it exists, so messages do not break the bar

    def log_change(msg):
        log_file.write(msg + "\n")
        log_file.flush()
        say[0](msg)

    curriculum = Curriculum(cfg.curriculum, log=log_change)
    elapsed0 = _resume(cfg, out, net, ppo, curriculum, log) if resume else _start(cfg, out)
    envs = ArenaVectorEnv(cfg.ppo.num_worlds, cfg.env, cfg.worlds, cfg.reward, robot=robot)
    stats = EpisodeStats(cfg.ppo.num_worlds, curriculum, REASONS)
    total = cfg.ppo.total_steps
    bar = _progress_bar(total, ppo.global_step) if progress else None
    if bar is not None:
        say[0] = bar.write
    t_start = time.perf_counter()
    last = {}
    try:
        while ppo.global_step < total:
            if ppo.updates % cfg.train.checkpoint_every == 0:
                # Restart every world from seeds of (seed, update): the point an exact resume starts from.
                envs.set_stage(curriculum.stage)
                obs, _ = envs.reset(seed=episode_seed(cfg.train.seed, ppo.updates))
                ppo.begin(obs)
                stats.reset_worlds()
            t0 = time.perf_counter()
            stats.clear()

            def on_step(reward, term, trunc, info):
                _check_stop()
                stats.on_step(reward, term, trunc, info, step=ppo.global_step)
                envs.set_stage(curriculum.stage)

            timing = ppo.collect(envs, on_step=on_step)
            t1 = time.perf_counter()
            losses = ppo.update(progress=ppo.global_step / total)
            elapsed = elapsed0 + time.perf_counter() - t_start
            row = _progress_row(cfg, net, ppo, curriculum, stats, losses, timing, t0, t1, elapsed)
            _append_row(csv_path, row)
            last = row
            if bar is not None:
                bar.update(min(ppo.global_step, total) - bar.n)
                bar.set_postfix(stage=curriculum.index, success=f"{row['success']:.2f}",
                                sps=f"{row['env_steps_per_s']:.0f}", refresh=False)
            done = ppo.global_step >= total
            _save(cfg, out, net, ppo, curriculum, elapsed, done)
            if ppo.updates % cfg.train.plot_every == 0 or done:
                plot_learning_curve(csv_path, out / "learning_curve.png",
                                    "ARENA PPO+GRU training" if cfg.train.network == "arena" else "CADRL PPO training")
    finally:
        if bar is not None:
            bar.close()
        log_file.close()
        envs.close()
    return last


# --- the loop's helpers -----------------------------------------------------------------
def _check_run_folder(out: Path, resume: bool) -> None:
    if not resume and (out / "progress.csv").exists():
        raise ConfigError(f"{out}: already holds a training run (progress.csv); pass --resume or choose another --out")
    if resume and not (out / "checkpoint.pt").is_file():
        raise ConfigError(f"{out / 'checkpoint.pt'}: no checkpoint to resume from")
    out.mkdir(parents=True, exist_ok=True)


def _start(cfg: TrainConfig, out: Path) -> float:
    """A new run: its config and an empty progress.csv. Returns the elapsed time so far (0)."""
    (out / "config.yaml").write_text(cfg.to_yaml(), encoding="utf-8")
    with open(out / "progress.csv", "w", newline="") as f:
        csv.DictWriter(f, fieldnames=CSV_FIELDS).writeheader()
    return 0.0


def _resume(cfg: TrainConfig, out: Path, net, ppo: PPO, curriculum: Curriculum, log) -> float:
    """Load checkpoint.pt into the network, PPO and curriculum; cut progress.csv back to it;
    log what the resume's config changes. Returns the run's elapsed seconds at the checkpoint."""
    ckpt_path, csv_path = out / "checkpoint.pt", out / "progress.csv"
    state = torch.load(ckpt_path, map_location="cpu", weights_only=True)
    if state.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError(f"{ckpt_path}: not a training checkpoint")
    net.load_state_dict(state["model"]["state_dict"])
    ppo.load_state_dict(state["ppo"])
    curriculum.load_state_dict(state["curriculum"])
    # Drop CSV rows written after the checkpoint: the resumed run writes them again.
    with open(csv_path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if int(r["update"]) <= ppo.updates]
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        w.writeheader()
        w.writerows(rows)
    log(f"resumed from {ckpt_path} at update {ppo.updates} ({ppo.global_step} env steps)")
    _log_config_changes(cfg, out, ppo, log)
    return float(state["elapsed_s"])


def _log_config_changes(cfg: TrainConfig, out: Path, ppo: PPO, log) -> None:
    """A resume may change parameters (--set): record what changed from which update on.
    A key the run's config.yaml lacks (added to the trainer later) held its default."""
    old_cfg = read_yaml(out / "config.yaml") if (out / "config.yaml").is_file() else {}
    new_cfg = yaml.safe_load(cfg.to_yaml())
    defaults = yaml.safe_load(default_config().to_yaml())
    changed = []
    for sec, body in new_cfg.items():
        old_sec = (old_cfg.get(sec) or {}).get("ros__parameters", {})
        for k, v in body["ros__parameters"].items():
            old = old_sec.get(k, defaults[sec]["ros__parameters"].get(k))
            if old != v:
                changed.append(f"{sec}.{k}: {old!r} -> {v!r}")
    if changed:
        with open(out / "changes.log", "a", encoding="utf-8") as f:
            f.write(f"from update {ppo.updates} ({ppo.global_step} env steps): {'; '.join(changed)}\n")
        (out / "config.yaml").write_text(cfg.to_yaml(), encoding="utf-8")
        log(f"changed on resume: {'; '.join(changed)}")


def _progress_bar(total: int, done: int):
    from tqdm import tqdm
    return tqdm(total=total, initial=min(done, total), unit="step", unit_scale=True, dynamic_ncols=True,
                file=sys.stderr)


def _progress_row(cfg, net, ppo: PPO, curriculum: Curriculum, stats, losses: dict, timing: dict, t0: float,
                  t1: float, elapsed: float) -> dict:
    """One progress.csv row for the update just made."""
    dt = time.perf_counter() - t0
    std = net.actor_log_std.detach().exp().tolist()
    return {"update": ppo.updates, "env_steps": ppo.global_step, "time_s": round(elapsed, 2),
            "env_steps_per_s": round(cfg.ppo.batch_size / dt, 1), "env_time_s": round(timing["env_time"], 3),
            "update_time_s": round(time.perf_counter() - t1, 3), "stage": curriculum.index,
            **stats.summary(), "rolling_success": curriculum.success_rate(), **losses,
            "action_std_v": std[0], "action_std_w": std[1]}


def _append_row(csv_path: Path, row: dict) -> None:
    with open(csv_path, "a", newline="") as f:
        csv.DictWriter(f, fieldnames=CSV_FIELDS).writerow({k: _fmt(row[k]) for k in CSV_FIELDS})


def _save(cfg: TrainConfig, out: Path, net, ppo: PPO, curriculum: Curriculum, elapsed: float, done: bool) -> None:
    """model.pt and checkpoint.pt every checkpoint_every updates (model.pt at the end too), a
    snapshot every snapshot_every updates and at the end."""
    meta = {"env_steps": ppo.global_step, "updates": ppo.updates, "stage": curriculum.index,
            "seed": cfg.train.seed}
    if cfg.train.network == "arena":
        meta["scan_size"] = cfg.env.scan_size
    # The end of the run is kept too: a later --resume --total-steps overwrites model.pt.
    if cfg.train.snapshot_every and (ppo.updates % cfg.train.snapshot_every == 0 or done):
        save_model(out / "snapshots" / f"model_{ppo.updates:06d}.pt", net, meta)
    if ppo.updates % cfg.train.checkpoint_every == 0 or done:
        save_model(out / "model.pt", net, meta)
        if ppo.updates % cfg.train.checkpoint_every == 0:
            ckpt = {"format": CHECKPOINT_FORMAT, "model": model_dict(net, meta), "ppo": ppo.state_dict(),
                    "curriculum": curriculum.state_dict(), "elapsed_s": elapsed}
            tmp = out / "checkpoint.tmp"
            torch.save(ckpt, tmp)
            os.replace(tmp, out / "checkpoint.pt")  # never a half-written checkpoint


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arena_planners.drl.train", description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(DEFAULT_CONFIG), help="training config (ROS-style sections)")
    ap.add_argument("--out", required=True, help="run folder (progress.csv, checkpoint.pt, model.pt, ...)")
    ap.add_argument("--resume", action="store_true", help="continue from --out/checkpoint.pt")
    ap.add_argument("--seed", type=int, default=None, help="override train.seed")
    ap.add_argument("--total-steps", type=int, default=None, help="override ppo.total_steps")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override one parameter (repeatable); on --resume the change is logged in changes.log")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    try:
        overrides: dict[str, dict] = {}
        if args.seed is not None:
            overrides.setdefault("train", {})["seed"] = args.seed
        if args.total_steps is not None:
            overrides.setdefault("ppo", {})["total_steps"] = args.total_steps
        for item in args.set:
            key, sep, value = item.partition("=")
            section, dot, name = key.partition(".")
            if not sep or not dot or section not in dict(SECTIONS, env=None):
                raise ConfigError(f"--set {item!r}: expected SECTION.KEY=VALUE with SECTION one of "
                                  f"{', '.join(dict(SECTIONS, env=None))}")
            try:
                overrides.setdefault(section, {})[name] = parse_scalar(value)
            except yaml.YAMLError:
                raise ConfigError(f"--set {item!r}: the value is not YAML") from None
        if args.resume:
            cfg_path = Path(args.out) / "config.yaml"
            if not cfg_path.is_file():
                raise ConfigError(f"{cfg_path}: no config of the run to resume")
            cfg = load_config(cfg_path, overrides)
        else:
            cfg = load_config(args.config, overrides)
        last = train(cfg, Path(args.out), resume=args.resume, progress=not args.no_progress)
    except ArenaError as e:
        print(f"error: {one_line(e)}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, SystemError) as e:  # SystemError: a Ctrl-C inside a compiled call
        if not is_interrupt(e):
            raise
        print(f"\ninterrupted: {Path(args.out)} keeps the last checkpoint; continue with --resume --out {args.out}",
              file=sys.stderr)
        return 130
    if last:
        print(f"done: {last['env_steps']} env steps in {last['time_s'] / 60:.1f} min, stage {last['stage']}, "
              f"last update success {last['success']:.2f}, rolling success {last['rolling_success']:.2f}; "
              f"model {Path(args.out) / 'model.pt'}")
    return 0


def stop_on_signals() -> None:
    """Ctrl-C (SIGINT) and SIGTERM end training the same way: the last checkpoint stays and
    ``--resume`` continues. Installed explicitly because a background job of a non-interactive
    shell inherits SIGINT as ignored, and Python then never raises KeyboardInterrupt. The
    handler only sets STOP; the loop raises KeyboardInterrupt at its next step, since an
    exception raised in a signal handler can land in a finaliser, where Python drops it."""
    def handler(signum, frame):
        STOP.set()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, handler)


if __name__ == "__main__":
    stop_on_signals()
    sys.exit(main())
