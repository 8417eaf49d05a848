"""What every arena_eval command line (and the launcher) shares: one-line errors, exit codes, the
episode options, the progress bar."""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from arena_sim.errors import ArenaError, ConfigError, is_interrupt, one_line
from arena_sim.scenario import DEFAULT_CELL

EXIT_USAGE = 2  # bad input (ArenaError, bad arguments): one line on stderr
EXIT_INTERRUPTED = 130  # Ctrl-C, as a shell reports SIGINT


class Parser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line (``error: ...``) and exit 2, like an ArenaError."""

    def error(self, message):  # noqa: D401 - argparse's hook
        print(f"error: {one_line(message)} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def add_episode_options(p: argparse.ArgumentParser, *, required: bool, planner_help: str, out_help: str) -> None:
    """The options of a run of episodes, shared by ``arena_eval.run`` (``required``: --map and
    --planner must be given) and ``arena_sim.bringup`` (defaults office and dwa)."""
    default_map = None if required else "office"
    default_planner = None if required else "dwa"
    obstacles, speed = DEFAULT_CELL
    p.add_argument("--map", required=required, default=default_map,
                   help="shipped map name (office, empty) or a map_server YAML path"
                        + ("" if required else f" (default {default_map})"))
    p.add_argument("--planner", required=required, default=default_planner, help=planner_help)
    p.add_argument("--planner-param", action="append", default=[], metavar="KEY=VALUE",
                   help="override one key of params/<planner>.yaml (repeatable), e.g. model_path=runs/NAME/model.pt")
    p.add_argument("--scenario", help="scenario YAML (wins over the map's obstacles_<N>.yaml)")
    p.add_argument("--obstacles", type=int, help=f"dynamic obstacles (default {obstacles}, or the --scenario's)")
    p.add_argument("--speed", type=float, help=f"obstacle speed in m/s (default {speed}, or the --scenario's)")
    p.add_argument("--episodes", type=int, default=20, help="episodes to run (default 20)")
    p.add_argument("--seed", type=int, default=1, help="suite seed (default 1)")
    p.add_argument("--cell-index", type=int, default=0, help="cell index in a suite grid, for its seeds (default 0)")
    p.add_argument("--out", type=Path, help=out_help)
    p.add_argument("--resume", action="store_true", help="continue the run in --out (finished episodes are kept)")
    p.add_argument("--record", action="store_true",
                   help="record the contract's topics as a rosbag2 (MCAP) under OUT/bags/ (open it in Foxglove, "
                        "ros2 bag play, or python -m arena_eval.replay)")
    p.add_argument("--record-topics", metavar="T1,T2", help="with --record: only these topics (e.g. /odom,/scan,/arena/events)")


def record_topics(args, recording: bool) -> tuple[str, ...]:
    """The topics a ``--record`` run writes: ``--record-topics`` (checked against the contract)
    or all of them. ConfigError for ``--record-topics`` without a recording to narrow."""
    from arena_sim.bag import RECORD_TOPICS, parse_topics
    if args.record_topics is None:
        return RECORD_TOPICS
    if not recording:
        raise ConfigError("--record-topics narrows a recording: give --record too")
    return parse_topics(args.record_topics)


def fail(message: str) -> int:
    print(f"error: {one_line(message)}", file=sys.stderr)
    return EXIT_USAGE


def interrupted(out_dir, finished: int) -> int:
    if out_dir is None:
        print("\ninterrupted (no --out given, nothing was kept)", file=sys.stderr)
    else:
        print(f"\ninterrupted: {finished} finished episodes are in {out_dir}/episodes.csv; "
              f"rerun the same command with --resume to continue", file=sys.stderr)
    return EXIT_INTERRUPTED


def stopped(error: BaseException, out_dir, writer) -> int:
    """The end of a run that stopped early; returns the exit code.

    Closes the results ``writer`` (if one was opened: finished episodes stay on disk),
    then prints one line: an ``ArenaError``'s message (exit 2), or for Ctrl-C/SIGTERM
    (``KeyboardInterrupt``, also the ``SystemError`` a compiled call turns one into:
    ``arena_sim.errors.is_interrupt``) how many episodes were kept and that --resume continues
    (130). Any other error is raised again, traceback and all: a bug, not an input.
    """
    if writer is not None:
        writer.close()
    if is_interrupt(error):
        return interrupted(out_dir, writer.finished if writer is not None else 0)
    if not isinstance(error, ArenaError):
        raise error
    return fail(str(error))


def progress(total: int, initial: int, desc: str, unit: str = "ep"):
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, desc=desc, unit=unit, dynamic_ncols=True, file=sys.stderr)


def stop_on_sigterm() -> None:
    """Treat SIGTERM (kill, a batch system's stop) like Ctrl-C: finished episodes stay
    written, worker processes are stopped, exit 130 with the --resume hint."""
    def handler(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, handler)
