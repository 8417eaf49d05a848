"""What every arena_eval command line shares: one-line errors, exit codes, the progress bar."""
from __future__ import annotations

import argparse
import signal
import sys

from arena_sim.errors import one_line

EXIT_USAGE = 2  # bad input (ArenaError, bad arguments): one line on stderr
EXIT_INTERRUPTED = 130  # Ctrl-C, as a shell reports SIGINT


class Parser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line (``error: ...``) and exit 2, like an ArenaError."""

    def error(self, message):  # noqa: D401 - argparse's hook
        print(f"error: {one_line(message)} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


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
    (``KeyboardInterrupt``) how many episodes were kept and that --resume continues (130).
    """
    if writer is not None:
        writer.close()
    if isinstance(error, KeyboardInterrupt):
        return interrupted(out_dir, writer.finished if writer is not None else 0)
    return fail(str(error))


def progress(total: int, initial: int, desc: str):
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, desc=desc, unit="ep", dynamic_ncols=True, file=sys.stderr)


def stop_on_sigterm() -> None:
    """Treat SIGTERM (kill, a batch system's stop) like Ctrl-C: finished episodes stay
    written, worker processes are stopped, exit 130 with the --resume hint."""
    def handler(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, handler)
