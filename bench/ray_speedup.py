"""Speed-up of the suite's Ray backend with 2 workers over 1, on this machine.

    .venv/bin/python bench/ray_speedup.py [--planner dwa] [--episodes 8] [--repeats 2] [--chunk 2]

Runs one small suite (both maps, 10 obstacles at 0.2 m/s, ``--episodes`` per cell) as
``python -m arena_eval.suite --backend ray --jobs N`` for N = 1 and 2, alternating the order over
``--repeats`` rounds so that a change in the machine's load hits both alike. Each run starts its
own local Ray instance, as a user's run does, so the wall time includes Ray's start-up. Checks
that every run wrote the same episodes.csv rows, then prints the wall times and, last,
``RESULT ray_speedup=<x> x`` (median of the rounds' 1-worker / 2-worker time ratios).
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUITE = """suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [10]
    speeds: [0.2]
    planners: [{planner}]
    episodes: {episodes}
    seed: 77
    waypoint_mode: ""
"""


def run_suite(suite: Path, out: Path, jobs: int, chunk: int) -> float:
    """Wall seconds of one Ray-backend suite run into ``out``."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "arena_eval.suite", "--suite", str(suite), "--out", str(out),
                    "--backend", "ray", "--jobs", str(jobs), "--chunk", str(chunk)],
                   cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def rows(out: Path) -> list[str]:
    return sorted((out / "episodes.csv").read_text().splitlines()[1:])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--planner", default="dwa")
    p.add_argument("--episodes", type=int, default=8, help="episodes per cell (2 cells)")
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--chunk", type=int, default=2, help="episodes per Ray task")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        suite = Path(tmp) / "suite.yaml"
        suite.write_text(SUITE.format(planner=a.planner, episodes=a.episodes))
        times: dict[int, list[float]] = {1: [], 2: []}
        reference = None
        for r in range(a.repeats):
            for jobs in ((1, 2) if r % 2 == 0 else (2, 1)):
                out = Path(tmp) / f"r{r}_j{jobs}"
                times[jobs].append(run_suite(suite, out, jobs, a.chunk))
                got = rows(out)
                reference = reference if reference is not None else got
                if got != reference:
                    print(f"rows of the {jobs}-worker run {r} differ from the first run's", file=sys.stderr)
                    return 1
                print(f"round {r}: {jobs} worker(s) {times[jobs][-1]:.1f} s", flush=True)
    ratios = [t1 / t2 for t1, t2 in zip(times[1], times[2])]
    print(f"{2 * a.episodes} episodes of {a.planner} per run; rows identical in every run")
    print(f"1 worker: {', '.join(f'{t:.1f}' for t in times[1])} s; 2 workers: "
          f"{', '.join(f'{t:.1f}' for t in times[2])} s; ratios {', '.join(f'{x:.2f}' for x in ratios)}")
    print(f"RESULT ray_speedup={statistics.median(ratios):.2f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
