"""The suite's Ray backend (``python -m arena_eval.suite ... --backend ray [--address HOST:PORT]``).

Ray is the engine this field already uses for sweeps (RLlib, Tune); it is an optional extra
(``pip install -e ".[cluster]"``). A task is one cell's chunk of episodes (``--chunk``, default
5): a worker builds the cell's cores once (``arena_eval.cell.run_one`` keeps them for the next
task of the same cell) and returns the finished episodes' records to the driver, which writes
them as the local backend does, so episodes.csv, summary.csv and the trajectories are the same
files for the same suite and seed. ``--resume`` works the same (finished episodes are not
sent again) and an interrupted run keeps every row written so far.

A task whose worker dies is run again by Ray (up to ``MAX_RETRIES`` times); the driver gets one
result per task and writes an episode only if it is not written yet, so every episode appears
once. Without ``--address`` a local Ray instance with ``--jobs`` CPUs is started and stopped
with the run; with it, the run joins that cluster (every node needs this repository installed,
as the driver has it) and leaves it running.
"""
from __future__ import annotations

import os
import socket
from collections.abc import Iterable, Iterator
from itertools import groupby
from pathlib import Path

from arena_eval.cell import CellSpec, run_one
from arena_eval.metrics import EpisodeRecord
from arena_eval.results import CellKey
from arena_sim.errors import ConfigError

MAX_RETRIES = 3
# Drill hook: when this names a file that does not exist yet, the first task creates it and
# kills its own worker (tests use it to check that a dead worker's episodes appear once).
KILL_ONCE_ENV = "ARENA_RAY_KILL_ONCE"


def _run_chunk(spec: CellSpec, episodes: list[int]) -> list[tuple[CellKey, EpisodeRecord]]:
    """In a Ray worker: run ``episodes`` of cell ``spec``."""
    marker = os.environ.get(KILL_ONCE_ENV)
    if marker and not Path(marker).exists():
        Path(marker).write_text(str(os.getpid()))
        os._exit(1)  # as a crashed or preempted worker would
    return [run_one((spec, k)) for k in episodes]


def chunks(tasks: Iterable[tuple[CellSpec, int]], size: int) -> list[tuple[CellSpec, list[int]]]:
    """(cell, episode) tasks -> (cell, up to ``size`` episodes), cell by cell in the tasks' order."""
    out = []
    for spec, group in groupby(tasks, key=lambda t: t[0]):
        eps = [k for _, k in group]
        out.extend((spec, eps[i:i + size]) for i in range(0, len(eps), size))
    return out


def check_address(address: str, timeout_s: float = 5.0) -> None:
    """ConfigError unless ``HOST:PORT`` accepts a TCP connection ('auto': Ray finds the local
    cluster); ray.init itself waits minutes for an address where nothing listens."""
    if address == "auto":
        return
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ConfigError(f"--address {address!r}: expected HOST:PORT of a Ray head node (or 'auto')")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as e:
        raise ConfigError(f"--address {address}: cannot join a Ray cluster there ({e.strerror or e}); start one with "
                          f"`ray start --head --port={port}`") from None


def run_tasks(tasks: list[tuple[CellSpec, int]], *, address: str | None, cpus: int,
              chunk: int) -> Iterator[tuple[CellKey, EpisodeRecord]]:
    """Run ``tasks`` on Ray; yields (cell key, record) per episode as each chunk finishes."""
    try:
        import ray
    except ImportError:
        raise ConfigError("--backend ray needs the ray package: pip install -e \".[cluster]\"") from None
    env = {KILL_ONCE_ENV: os.environ[KILL_ONCE_ENV]} if os.environ.get(KILL_ONCE_ENV) else {}
    try:
        if address:
            ray.init(address=address, log_to_driver=False, runtime_env={"env_vars": env} if env else None)
        else:
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": env} if env else None)
    except (ConnectionError, RuntimeError, ValueError) as e:
        raise ConfigError(f"--address {address}: cannot join a Ray cluster there ({str(e).splitlines()[0]})"
                          if address else f"cannot start a local Ray instance: {str(e).splitlines()[0]}") from None
    try:
        remote = ray.remote(max_retries=MAX_RETRIES)(_run_chunk)
        pending = [remote.remote(spec, eps) for spec, eps in chunks(tasks, chunk)]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    results = ray.get(ref)
                except ray.exceptions.WorkerCrashedError:
                    raise ConfigError(f"a Ray worker died {MAX_RETRIES + 1} times on one chunk; the rows written "
                                      "so far are kept (rerun with --resume)") from None
                except ray.exceptions.RayTaskError as e:
                    cause = e.cause if isinstance(e.cause, Exception) else e
                    raise cause from None
                yield from results
    finally:
        ray.shutdown()
