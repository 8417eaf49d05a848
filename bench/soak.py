"""Soak: a long ROS-mode suite with every node's memory sampled (target: growth < 50 MB per node).

    .venv/bin/python bench/soak.py [--episodes 200] [--interval 2] [--out DIR] [-- BRINGUP ARGS...]

Runs ``python -m arena_sim.bringup --map empty --episodes N --out DIR`` (plus any bringup
arguments after ``--``) and reads each node's resident memory (VmRSS from /proc) every
``--interval`` wall seconds, with the number of episodes written so far. A node's growth is
its RSS at the end minus its RSS once the first episode is written (start-up, imports and
compilation are not growth). Writes DIR/soak_rss.csv (one row per sample and node) and prints
a table. Last line: ``RESULT soak_max_growth_mb=<largest growth of any node> MB``.
"""
from __future__ import annotations

import argparse
import random
import csv
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from arena_eval.drill import BringupProcess, rows_written  # noqa: E402

TARGET_MB = 50.0


def rss_mb(pid: int) -> float | None:
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def main() -> int:
    argv = sys.argv[1:]
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--interval", type=float, default=2.0, help="seconds between samples (default 2)")
    ap.add_argument("--out", type=Path, help="results folder (default: a temporary one)")
    args = ap.parse_args(argv[:argv.index("--")] if "--" in argv else argv)
    with tempfile.TemporaryDirectory(prefix="arena_soak_") as tmp:
        out = (args.out or Path(tmp) / "soak").resolve()
        run = BringupProcess(["--map", "empty", "--episodes", str(args.episodes), "--out", str(out), *extra],
                             random.SystemRandom().randrange(120, 230))
        samples: list[tuple[float, int, str, float]] = []  # (wall s, episodes written, node, RSS MB)
        t0 = time.monotonic()
        last_report = -1
        while run.proc.poll() is None:
            done = rows_written(out / "episodes.csv")
            for name, pid in run.pids().items():
                mb = rss_mb(pid)
                if mb is not None:
                    samples.append((time.monotonic() - t0, done, name, mb))
            if done // 20 != last_report:
                last_report = done // 20
                print(f"  {done}/{args.episodes} episodes, {time.monotonic() - t0:.0f} s", file=sys.stderr, flush=True)
            time.sleep(args.interval)
        rc = run.wait(60)
        if rc != 0:
            print(f"bringup failed (exit {rc}): {run.err.strip()[-500:]}", file=sys.stderr)
            return 1
        out.mkdir(parents=True, exist_ok=True)
        with open(out / "soak_rss.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["wall_s", "episodes_written", "node", "rss_mb"])
            w.writerows((f"{t:.1f}", k, n, f"{mb:.1f}") for t, k, n, mb in samples)
        wall = time.monotonic() - t0
        print(f"soak: {args.episodes} episodes in {wall / 60:.1f} min; samples in {out / 'soak_rss.csv'}")
        print("| node | RSS after episode 1 [MB] | RSS at the end [MB] | peak [MB] | growth [MB] |")
        print("|---|---:|---:|---:|---:|")
        worst = 0.0
        for name in sorted({n for _, _, n, _ in samples}):
            mine = [(k, mb) for _, k, n, mb in samples if n == name]
            warm = [mb for k, mb in mine if k >= 1] or [mine[-1][1]]
            growth = warm[-1] - warm[0]
            worst = max(worst, growth)
            print(f"| {name} | {warm[0]:.1f} | {warm[-1]:.1f} | {max(mb for _, mb in mine):.1f} | {growth:+.1f} |")
    print(f"target: growth < {TARGET_MB:g} MB per node: {'met' if worst < TARGET_MB else 'MISSED'}")
    print(f"RESULT soak_max_growth_mb={worst:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
