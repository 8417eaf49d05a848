"""Benchmark suite: a grid maps x obstacle counts x speeds x planners x episodes, headless.

    python -m arena_eval.suite --suite params/suite_dwa_quick.yaml --out DIR [--resume] [--jobs 2]

A suite file is a ROS 2 style parameter file, node section ``suite``::

    suite:
      ros__parameters:
        maps: [office, empty]        # shipped names or map_server YAML paths
        obstacles: [5, 10, 20]
        speeds: [0.1, 0.2, 0.3]      # obstacle speed, m/s
        planners: [dwa]
        episodes: 20
        seed: 1                      # suite seed
        waypoint_mode: ""            # "" = params/waypoint.yaml, or spatial_horizon | subsample

The cell index of (map, obstacles, speed) is its position in maps x obstacles x speeds
(row-major, planners not counted), so every planner meets the same episodes and adding a
planner to a suite changes no seed. Writes the same files as arena_eval.run into DIR;
``--jobs N`` runs episodes in N worker processes (results are identical to --jobs 1);
``--backend ray [--address HOST:PORT]`` runs them as Ray tasks on a cluster, with the same
results (``arena_eval.ray_backend``).
"""
from __future__ import annotations

import itertools
import multiprocessing as mp
import signal
import sys
from dataclasses import dataclass
from pathlib import Path

from arena_eval import cli
from arena_eval.cell import WAYPOINT_MODES, CellRunner, CellSpec, run_one
from arena_eval.results import ResultsWriter
from arena_eval.tables import long_table
from arena_sim.errors import ArenaError
from arena_sim.params import load_params, param


@dataclass(frozen=True)
class SuiteParams:
    maps: tuple[str, ...] = param(("office", "empty"), help="maps: shipped names or map_server YAML paths")
    obstacles: tuple[int, ...] = param((5, 10, 20), 0, 1000, help="dynamic obstacle counts")
    speeds: tuple[float, ...] = param((0.1, 0.2, 0.3), 0.0, 10.0, help="obstacle speeds [m/s]")
    planners: tuple[str, ...] = param(("dwa",), help="local planner names")
    episodes: int = param(20, 1, 100000, help="episodes per cell")
    seed: int = param(1, 0, None, help="suite seed (episode seeds: arena_sim.seeds)")
    waypoint_mode: str = param("", choices=("",) + WAYPOINT_MODES,
                               help="intermediate planner mode; empty = params/waypoint.yaml")

    def __post_init__(self):
        for key in ("maps", "obstacles", "speeds", "planners"):
            values = getattr(self, key)
            if not values:
                raise ValueError(f"key '{key}' must list at least one value")
            if len(set(values)) != len(values):
                raise ValueError(f"key '{key}' = {list(values)} lists a value twice")

    @classmethod
    def load(cls, path: str | Path) -> "SuiteParams":
        return load_params(cls, path, "suite")


def grid(suite: SuiteParams) -> list[CellSpec]:
    """The suite's cells in run order: scenario-major (cell_index), then planner."""
    specs = []
    scenarios = itertools.product(suite.maps, suite.obstacles, suite.speeds)
    for cell_index, (map_, n, v) in enumerate(scenarios):
        for planner in suite.planners:
            specs.append(CellSpec(planner=planner, map=map_, obstacles=n, speed=v, seed=suite.seed,
                                  cell_index=cell_index, waypoint_mode=suite.waypoint_mode or None,
                                  wire="values"))
    return specs


def _ignore_sigint():
    # Workers leave Ctrl-C to the parent, which stops them and keeps what is written.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _check_cells(specs: list[CellSpec]) -> None:
    """Fail fast, before hours of running: every planner, map and scenario must load."""
    seen = set()
    for spec in specs:
        probe = (spec.planner, spec.map, spec.obstacles)
        if probe not in seen:
            seen.add(probe)
            CellRunner(spec)


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m arena_eval.suite", description=__doc__.split("\n\n")[0])
    p.add_argument("--suite", required=True, type=Path, help="suite file (params/suite_*.yaml)")
    p.add_argument("--out", required=True, type=Path, help="results directory")
    p.add_argument("--resume", action="store_true", help="continue the run in --out, skipping finished episodes")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--episodes", type=int, default=None,
                   help="run only the first N episodes of every cell (a chunk of a long grid: the table fills evenly; "
                        "a later --resume with a larger N or none goes on)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local: --jobs worker processes here (default); ray: Ray tasks (see arena_eval.ray_backend)")
    p.add_argument("--address", help="ray: HOST:PORT of a running Ray cluster (default: a local instance with "
                                     "--jobs CPUs)")
    p.add_argument("--chunk", type=int, default=5, help="ray: episodes per task (default 5)")
    args = p.parse_args(argv)
    if args.jobs < 1:
        return cli.fail(f"--jobs = {args.jobs} must be >= 1")
    if args.chunk < 1:
        return cli.fail(f"--chunk = {args.chunk} must be >= 1")
    if args.address and args.backend != "ray":
        return cli.fail("--address needs --backend ray")
    if args.address:
        from arena_eval.ray_backend import check_address
        try:
            check_address(args.address)
        except ArenaError as e:
            return cli.fail(str(e))
    if args.episodes is not None and args.episodes < 1:
        return cli.fail(f"--episodes = {args.episodes} must be >= 1")
    writer = None
    try:
        suite = SuiteParams.load(args.suite)
        specs = grid(suite)
        _check_cells(specs)
        writer = ResultsWriter(args.out, [s.key for s in specs], resume=args.resume)
        episodes = suite.episodes if args.episodes is None else min(args.episodes, suite.episodes)
        tasks = [(s, k) for s in specs for k in range(episodes) if not writer.done(s.key, k)]
        total = len(specs) * episodes
        with cli.progress(total, total - len(tasks), args.suite.stem) as bar:
            pool = None
            if args.backend == "ray":
                from arena_eval.ray_backend import run_tasks
                results = run_tasks(tasks, address=args.address, cpus=args.jobs, chunk=args.chunk)
            elif args.jobs == 1:
                results = map(run_one, tasks)
            else:
                pool = mp.get_context("spawn").Pool(args.jobs, initializer=_ignore_sigint)
                results = pool.imap_unordered(run_one, tasks, chunksize=1)
            try:
                for key, rec in results:
                    if writer.done(key, rec.episode):  # (a retried Ray task) each episode once
                        continue
                    writer.write(key, rec)
                    bar.update(1)
            finally:
                if pool is not None:
                    pool.terminate()
                    pool.join()
        summaries = writer.finish()
    except (ArenaError, KeyboardInterrupt, SystemError) as e:  # SystemError: a Ctrl-C in a compiled call
        return cli.stopped(e, args.out, writer)
    print(long_table(summaries))
    print(f"results in {args.out}/ (episodes.csv, summary.csv, trajectories/)")
    return 0


if __name__ == "__main__":
    cli.stop_on_sigterm()
    sys.exit(main())
