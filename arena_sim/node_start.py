"""How the launcher starts a node process: ``python -m arena_sim.node_start MODULE [ARGS...]``.

Runs before the node's own (slow) imports of rclpy, numba and torch:
- SIGINT, SIGTERM and SIGHUP end the process quietly (exit 128 + signal) until the node's run
  loop installs its own handlers, so a Ctrl-C during start-up prints no traceback;
- the process asks Linux to send it SIGTERM when the launcher dies (``PR_SET_PDEATHSIG``), and
  exits at once if the launcher is already gone (``ARENA_LAUNCHER_PID``), so a killed launcher
  or a closed terminal leaves no node running.
Then it runs ``MODULE`` as ``__main__`` with the remaining arguments, as ``python -m`` would.

``ARENA_PROFILE_DIR=DIR``: the node runs under cProfile, timed by its main thread's CPU time
(what the executor, the callbacks and the message conversions cost, not the waits), and
writes ``DIR/<MODULE>.prof`` when it stops (read it with ``python -m pstats``).
"""
from __future__ import annotations

import ctypes
import os
import runpy
import signal
import sys

LAUNCHER_PID_ENV = "ARENA_LAUNCHER_PID"
PROFILE_DIR_ENV = "ARENA_PROFILE_DIR"
PR_SET_PDEATHSIG = 1  # linux/prctl.h
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _quiet_exit(signum, _frame):
    os._exit(128 + signum)  # nothing to clean up yet: no node, no results


def die_with_parent() -> None:
    """SIGTERM this process when its parent dies; exit now if the launcher is gone already."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    launcher = os.environ.get(LAUNCHER_PID_ENV, "")
    if launcher.isdigit() and os.getppid() != int(launcher):
        os._exit(128 + signal.SIGTERM)  # the launcher died between fork and prctl


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    for s in STOP_SIGNALS:
        signal.signal(s, _quiet_exit)
    die_with_parent()
    if not argv:
        print("usage: python -m arena_sim.node_start MODULE [ARGS...]", file=sys.stderr)
        raise SystemExit(2)
    sys.argv = [argv[0]] + argv[1:]
    profile_dir = os.environ.get(PROFILE_DIR_ENV)
    if not profile_dir:
        runpy.run_module(argv[0], run_name="__main__", alter_sys=True)
        return
    import cProfile
    import time
    profiler = cProfile.Profile(time.thread_time)
    profiler.enable()
    try:
        runpy.run_module(argv[0], run_name="__main__", alter_sys=True)
    finally:
        profiler.disable()
        os.makedirs(profile_dir, exist_ok=True)
        profiler.dump_stats(os.path.join(profile_dir, f"{argv[0]}.prof"))


if __name__ == "__main__":
    main()
