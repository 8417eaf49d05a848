"""``python -m arena_eval.drill``: the reliability drill, fault probes against the real launcher.

    python -m arena_eval.drill [--probes NAME[,NAME...]] [--out DIR] [--episodes 4]

Each probe starts ``python -m arena_sim.bringup`` on a short suite (the empty map, two
obstacles crossing a 6 m way, planner dwa) in a ROS domain of its own, does one fault, and
checks what a user relies on: the exit code, a message that names the cause, no node left
running, the rows written before the fault kept, and, where the fault cut a suite short,
that ``--resume`` makes episodes.csv equal to an uninterrupted run's.

Probes (default all):
  kill-<node>         SIGKILL of one node once the first episode is written (simulator,
                      global_planner, waypoint_generator, local_planner, evaluator): exit 1
                      naming the node and "killed by signal 9"
  kill-launcher       SIGKILL of the launcher: its nodes die with it (PR_SET_PDEATHSIG)
  hup-launcher        SIGHUP of the launcher (a closed terminal): exit 130, nodes stopped
  stop-local_planner  SIGSTOP of the local planner: the simulator gives up after its
                      lockstep_stall_s (60 s), exit 1 "stalled", and no row for that episode
  ctrl-c-startup      SIGINT as soon as the last node is started, while the nodes still
                      import: exit 130, no traceback
It prints a table (markdown) and exits 0 when every probe passed, 1 otherwise. Run time is
about 5 minutes, most of it the stall probe's wait.
"""
from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from arena_eval.cli import EXIT_INTERRUPTED, Parser, fail
from arena_sim.params import REPO_ROOT

NODES = ("simulator", "global_planner", "waypoint_generator", "local_planner", "evaluator")
PROBES = tuple(f"kill-{n}" for n in NODES) + ("kill-launcher", "hup-launcher", "stop-local_planner",
                                                "ctrl-c-startup")
SUITE_TIMEOUT_S = 240.0  # wall seconds a drill suite may take before it counts as hung
STALL_TIMEOUT_S = 120.0  # the simulator's lockstep_stall_s (60 s) plus the stop escalation
# Start and goal 6 m apart on the empty map; two slow obstacles cross between them.
SCENARIO = """\
name: drill_empty_crossing
start: [9.0, 12.5, 0.0]
goal: [15.0, 12.5]
obstacles:
- {count: 1, radius: [0.2, 0.3], speed: 0.15, motion: waypoints, waypoints: [[11.0, 10.0], [11.0, 15.0]],
   mode: yoyo, jitter: 1.0}
- {count: 1, radius: [0.2, 0.3], speed: 0.15, motion: waypoints, waypoints: [[13.0, 15.0], [13.0, 10.0]],
   mode: yoyo, jitter: 1.0}
"""


class BringupProcess:
    """``python -m arena_sim.bringup ARGS --domain-id N`` as a child, its output read line by line."""

    def __init__(self, args: list[str], domain_id: int, env: dict | None = None):
        self.domain_id = domain_id
        self.proc = subprocess.Popen([sys.executable, "-m", "arena_sim.bringup", "--domain-id", str(domain_id), *args],
                                     cwd=REPO_ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, errors="replace")
        self.lines: list[str] = []
        self._err: list[str] = []
        # One reader per pipe (communicate() would race these readers for the same data).
        self._readers = [threading.Thread(target=self._read, args=(pipe, sink), daemon=True)
                         for pipe, sink in ((self.proc.stdout, self.lines), (self.proc.stderr, self._err))]
        for t in self._readers:
            t.start()

    @staticmethod
    def _read(pipe, sink):
        for line in pipe:
            sink.append(line)

    @property
    def err(self) -> str:
        return "".join(self._err)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def pids(self) -> dict[str, int]:
        found = (re.match(r"\[bringup\] started (\S+) \(pid (\d+)\)", ln) for ln in list(self.lines))
        return {m.group(1): int(m.group(2)) for m in found if m}

    def has(self, text: str) -> bool:
        return any(text in ln for ln in list(self.lines))

    def wait(self, timeout: float) -> int | None:
        """The exit code, or None after ``timeout`` (the launcher is then Ctrl-C'd, then killed)."""
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            return None
        for t in self._readers:
            t.join(timeout=5)
        return self.proc.returncode


def gone(pid: int) -> bool:
    """Whether process ``pid`` has stopped running (a zombie of a dead child counts as stopped)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] == "Z"
    except OSError:
        return True


def wait_until(cond, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.05)
    return bool(cond())


@dataclass
class Outcome:
    probe: str
    exit_code: str = "-"
    expected: str = "-"
    seconds: float | None = None  # from the fault to the launcher's exit
    message: str = ""
    nodes_left: int | None = None
    rows_kept: bool | None = None
    resume_identical: bool | None = None
    problem: str = ""

    @property
    def passed(self) -> bool:
        return not self.problem

    def cells(self) -> list[str]:
        def yes(v):
            return "-" if v is None else ("yes" if v else "NO")
        message = re.sub(r" \(log: [^)]*\)", "", self.message)  # the run's folder is gone with the drill
        return [self.probe, f"{self.exit_code} ({self.expected})", "-" if self.seconds is None else f"{self.seconds:.1f}",
                message[:80].replace("|", "/"), "-" if self.nodes_left is None else str(self.nodes_left),
                yes(self.rows_kept), yes(self.resume_identical), "pass" if self.passed else f"FAIL: {self.problem}"]


class Drill:
    def __init__(self, out: Path, episodes: int, seed: int = 7):
        self.out, self.episodes, self.seed = out, episodes, seed
        self.scenario = out / "scenario.yaml"
        self.scenario.write_text(SCENARIO)
        self._domain = random.SystemRandom().randrange(120, 200)
        self._reference: str | None = None

    def _next_domain(self) -> int:
        self._domain += 1
        return self._domain

    def suite_args(self, out: Path, resume: bool = False) -> list[str]:
        args = ["--map", "empty", "--scenario", str(self.scenario), "--planner", "dwa", "--episodes",
                str(self.episodes), "--seed", str(self.seed), "--out", str(out)]
        return args + (["--resume"] if resume else [])

    def start(self, out: Path, resume: bool = False) -> BringupProcess:
        return BringupProcess(self.suite_args(out, resume), self._next_domain())

    def reference(self) -> str:
        """episodes.csv of the uninterrupted suite (run once)."""
        if self._reference is None:
            run = self.start(self.out / "reference")
            if run.wait(SUITE_TIMEOUT_S) != 0:
                raise RuntimeError(f"the uninterrupted reference suite failed: {run.err.strip()[-300:]}")
            self._reference = (self.out / "reference" / "episodes.csv").read_text()
        return self._reference

    # --- probes ---------------------------------------------------------------------------
    def run(self, probe: str) -> Outcome:
        out = self.out / probe
        o = Outcome(probe)
        try:
            if probe == "ctrl-c-startup":
                self._ctrl_c_startup(out, o)
            else:
                self._mid_suite(probe, out, o)
        except Exception as e:  # a drill reports every probe, whatever one of them hit
            o.problem = o.problem or f"{type(e).__name__}: {e}"
        return o

    def _ctrl_c_startup(self, out: Path, o: Outcome) -> None:
        run = self.start(out)
        # The moment the last node is started, every node is still importing.
        if not wait_until(lambda: len(run.pids()) == len(NODES) or run.proc.poll() is not None, 120):
            raise RuntimeError("the nodes did not start")
        t0 = time.monotonic()
        run.proc.send_signal(signal.SIGINT)
        rc = run.wait(60)
        o.seconds, o.expected, o.exit_code = time.monotonic() - t0, str(EXIT_INTERRUPTED), str(rc)
        pids = run.pids()
        wait_until(lambda: all(gone(p) for p in pids.values()), 30)
        o.nodes_left = sum(not gone(p) for p in pids.values())
        o.message = _last_line(run.err) or _last_line(run.output)
        if rc != EXIT_INTERRUPTED:
            o.problem = f"exit code {rc}"
        elif "Traceback" in run.output + run.err:
            o.problem = "a traceback was printed"
        elif o.nodes_left:
            o.problem = f"{o.nodes_left} node(s) still running"

    def _mid_suite(self, probe: str, out: Path, o: Outcome) -> None:
        reference = self.reference()
        run = self.start(out)
        csv = out / "episodes.csv"
        if not wait_until(lambda: rows_written(csv) >= 1 or run.proc.poll() is not None, SUITE_TIMEOUT_S):
            raise RuntimeError("no episode was written")
        pids = run.pids()
        if run.proc.poll() is not None or rows_written(csv) >= self.episodes:
            raise RuntimeError("the suite ended before the fault (episodes too short)")
        before = csv.read_text()
        kind, _, target = probe.partition("-")
        t0 = time.monotonic()
        if target == "launcher":
            run.proc.send_signal(signal.SIGKILL if kind == "kill" else signal.SIGHUP)
        else:
            os.kill(pids[target], signal.SIGKILL if kind == "kill" else signal.SIGSTOP)
        rc = run.wait(STALL_TIMEOUT_S if kind == "stop" else 60)
        o.seconds, o.exit_code = time.monotonic() - t0, str(rc)
        o.message = _last_line(run.err) or _last_line(run.output)
        if (kind, target) == ("kill", "launcher"):
            o.message = "(none: kill -9 leaves the launcher no last word)"
        if target == "launcher":
            # kill -9: the launcher prints nothing; its nodes must still go (within 30 s)
            o.expected = str(-signal.SIGKILL) if kind == "kill" else str(EXIT_INTERRUPTED)
            want = "" if kind == "kill" else "interrupted"
        else:
            o.expected = "1"
            want = f"node '{target}' was killed by signal 9" if kind == "kill" else "stall"
        wait_until(lambda: all(gone(p) for p in pids.values()), 30)
        o.nodes_left = sum(not gone(p) for p in pids.values())
        for p in pids.values():  # a stopped node left over would hold its domain
            if not gone(p):
                for sig in (signal.SIGCONT, signal.SIGKILL):
                    try:
                        os.kill(p, sig)
                    except ProcessLookupError:
                        pass
        after = csv.read_text() if csv.is_file() else ""
        o.rows_kept = after.startswith(before)
        stalled_row = ",stalled," in after
        resumed = self.start(out, resume=True)
        resumed_rc = resumed.wait(SUITE_TIMEOUT_S)
        o.resume_identical = resumed_rc == 0 and csv.read_text() == reference
        if o.exit_code != o.expected:
            o.problem = f"exit code {o.exit_code}"
        elif want and want not in run.err + run.output:
            o.problem = f"no message with '{want}'"
        elif o.nodes_left:
            o.problem = f"{o.nodes_left} node(s) still running"
        elif not o.rows_kept:
            o.problem = "rows written before the fault were lost"
        elif stalled_row:
            o.problem = "a stalled episode was filed as a result"
        elif not o.resume_identical:
            o.problem = f"--resume (exit {resumed_rc}) did not give the uninterrupted rows"


def rows_written(csv: Path) -> int:
    """Data rows in an episodes.csv (0 while it does not exist)."""
    try:
        return max(0, len([ln for ln in csv.read_text().splitlines() if ln.strip()]) - 1)
    except OSError:
        return 0


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return lines[-1] if lines else ""


HEADER = ["Probe", "Exit (expected)", "Seconds to exit", "Last message", "Nodes left", "Rows kept",
          "Resume = uninterrupted", "Result"]


def markdown(outcomes: list[Outcome]) -> str:
    rows = [HEADER, ["---"] * len(HEADER)] + [o.cells() for o in outcomes]
    return "\n".join("| " + " | ".join(r) + " |" for r in rows)


def main(argv: list[str] | None = None) -> int:
    p = Parser(prog="python -m arena_eval.drill", description=__doc__.split("\n")[0])
    p.add_argument("--probes", default=",".join(PROBES), help=f"comma-separated probes (default all: {', '.join(PROBES)})")
    p.add_argument("--out", type=Path, help="folder for the probes' runs (default: a temporary folder)")
    p.add_argument("--episodes", type=int, default=4, help="episodes of each probe's suite (default 4)")
    args = p.parse_args(argv)
    probes = [s.strip() for s in args.probes.split(",") if s.strip()]
    unknown = [s for s in probes if s not in PROBES]
    if unknown or not probes:
        return fail(f"--probes: unknown probe '{unknown[0] if unknown else ''}' (available: {', '.join(PROBES)})")
    if args.episodes < 2:
        return fail(f"--episodes = {args.episodes} must be >= 2 (a fault comes after the first episode)")
    with tempfile.TemporaryDirectory(prefix="arena_drill_") as tmp:
        out = (args.out or Path(tmp)).resolve()
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            return fail(f"--out {out}: cannot create it: {e.strerror}")
        drill = Drill(out, args.episodes)
        outcomes = []
        try:
            for i, probe in enumerate(probes, 1):
                print(f"[{i}/{len(probes)}] {probe} ...", file=sys.stderr, flush=True)
                outcomes.append(drill.run(probe))
        except KeyboardInterrupt:
            print("\ninterrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        print(markdown(outcomes))
    failed = [o.probe for o in outcomes if not o.passed]
    print(f"\n{len(outcomes) - len(failed)} of {len(outcomes)} probes passed" +
          (f"; failed: {', '.join(failed)}" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
