"""The whole navigation graph in lockstep over DDS, and its equivalence with headless mode.

One lockstep run of ``python -m arena_sim.bringup`` (simulator, A*, waypoint, DWA and
evaluator as separate processes, in a fresh domain, logs in a temporary folder, with a wall
timeout) on the shipped empty map: a short scenario with two slow obstacles crossing the
robot's way. The end-to-end test asks for a success in DIR/episodes.csv; the equivalence
test runs the same episodes headless (``python -m arena_eval.run``, same seed) and asserts
that every column of every row is equal.
"""
from __future__ import annotations

import csv
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from ros_nav_harness import fresh_domain_id  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EPISODES = 3
SEED = 5
WALL_TIMEOUT_S = 150
# Start and goal 6 m apart in the open; two slow obstacles cross between them (their
# routes are shifted per episode, so the episodes differ).
SCENARIO = """\
name: e2e_empty_crossing
start: [9.0, 12.5, 0.0]
goal: [15.0, 12.5]
obstacles:
- count: 1
  radius: [0.2, 0.3]
  speed: 0.15
  motion: waypoints
  waypoints: [[11.0, 10.0], [11.0, 15.0]]
  mode: yoyo
  jitter: 1.0
- count: 1
  radius: [0.2, 0.3]
  speed: 0.15
  motion: waypoints
  waypoints: [[13.0, 15.0], [13.0, 10.0]]
  mode: yoyo
  jitter: 1.0
"""


def run_bringup(args: list[str], tmp: Path, domain_id: int | None = None) -> subprocess.CompletedProcess:
    """Run the launcher with a wall timeout; on timeout Ctrl-C it, so that it stops its nodes
    (they lead their own sessions and would outlive a killed launcher)."""
    env = dict(os.environ, ROS_LOG_DIR=str(tmp / "ros_log"), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    domain_id = fresh_domain_id() if domain_id is None else domain_id
    cmd = [sys.executable, "-m", "arena_sim.bringup", "--domain-id", str(domain_id)] + args
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=WALL_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
        pytest.fail(f"bringup did not finish within {WALL_TIMEOUT_S} s:\n{out[-3000:]}{err[-2000:]}")
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def read_rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("graph")
    scenario = tmp / "scenario.yaml"
    scenario.write_text(SCENARIO)
    out = tmp / "ros"
    proc = run_bringup(["--map", "empty", "--scenario", str(scenario), "--planner", "dwa", "--episodes",
                        str(EPISODES), "--seed", str(SEED), "--out", str(out)], tmp)
    return proc, out, scenario


def test_lockstep_graph_reaches_the_goal(lockstep_run):
    proc, out, _ = lockstep_run
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    rows = read_rows(out / "episodes.csv")
    assert [r["episode"] for r in rows] == [str(k) for k in range(EPISODES)]
    assert any(r["success"] == "1" and r["reason"] == "goal" for r in rows), rows
    assert (out / "summary.csv").is_file()
    assert len(list((out / "trajectories").glob("*.json"))) == EPISODES
    # Every step was answered in lockstep: no stalled episode.
    assert all(r["reason"] != "stalled" for r in rows)


def test_lockstep_and_headless_give_identical_rows(lockstep_run, tmp_path):
    proc, out, scenario = lockstep_run
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    headless = tmp_path / "headless"
    run = subprocess.run([sys.executable, "-m", "arena_eval.run", "--map", "empty", "--scenario", str(scenario),
                          "--planner", "dwa", "--episodes", str(EPISODES), "--seed", str(SEED),
                          "--out", str(headless)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    ros_rows, headless_rows = read_rows(out / "episodes.csv"), read_rows(headless / "episodes.csv")
    assert len(ros_rows) == EPISODES
    for ros_row, headless_row in zip(ros_rows, headless_rows):
        assert ros_row == headless_row  # every column: reason, time, path, collisions, replans, ...
    # The episodes differ from each other, so the comparison is not of one episode thrice.
    assert len({(r["time_s"], r["path_m"]) for r in ros_rows}) > 1 or any(r["replans"] != "0" for r in ros_rows)


def test_resumed_run_gives_the_uninterrupted_rows_and_simulates_only_the_missing(lockstep_run, tmp_path):
    """A run interrupted after its first episode (its results directory cut to that row, as
    the per-episode flush leaves it) and resumed: only the missing episodes are simulated,
    with their own seeds, and the final episodes.csv equals the uninterrupted run's."""
    proc, out, scenario = lockstep_run
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    full = (out / "episodes.csv").read_text()
    resumed = tmp_path / "resumed"
    (resumed / "trajectories").mkdir(parents=True)
    lines = full.splitlines(keepends=True)
    (resumed / "episodes.csv").write_text("".join(lines[:2]))  # header + episode 0
    for traj in (out / "trajectories").glob("*_ep0.json"):
        (resumed / "trajectories" / traj.name).write_bytes(traj.read_bytes())
    run = run_bringup(["--map", "empty", "--scenario", str(scenario), "--planner", "dwa", "--episodes",
                       str(EPISODES), "--seed", str(SEED), "--out", str(resumed), "--resume"], tmp_path)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
    assert f"1 of {EPISODES} episode(s) already in" in run.stdout
    logs = "".join(f"\n--- {log.name}\n" + log.read_text()[-1500:] for log in sorted((resumed / "logs").glob("*.log"))
                   if not log.name.startswith("python_"))
    assert (resumed / "episodes.csv").read_text() == full, logs
    sim_log = (resumed / "logs" / "simulator.log").read_text()
    assert "episode(s) 0 finished before: not simulated" in sim_log
    assert f"suite finished: {EPISODES - 1} episode(s)" in sim_log
    assert len(list((resumed / "trajectories").glob("*.json"))) == EPISODES


def _suite_args(scenario: Path, seed: int, out: Path) -> list[str]:
    return ["--map", "empty", "--scenario", str(scenario), "--planner", "dwa", "--episodes", str(EPISODES),
            "--seed", str(seed), "--out", str(out)]


def test_two_graphs_side_by_side_give_the_rows_of_each_alone(lockstep_run, tmp_path):
    """Isolation: two bringups at once, on two domain ids, one with the fixture's seed and one
    with another. Each gives the rows it gives alone (the fixture's run, and headless mode,
    which equals a graph alone by the test above): no message crosses between the graphs."""
    proc, out, scenario = lockstep_run
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    domain_a = fresh_domain_id()
    domain_b = domain_a + 1 if domain_a < 229 else domain_a - 1
    runs: dict[str, subprocess.CompletedProcess] = {}
    jobs = [threading.Thread(target=lambda name=name, seed=seed, dom=dom: runs.__setitem__(
                name, run_bringup(_suite_args(scenario, seed, tmp_path / name), tmp_path / name, dom)))
            for name, seed, dom in (("a", SEED, domain_a), ("b", SEED + 1, domain_b))]
    for job in jobs:
        job.start()
    for job in jobs:
        job.join()
    for name in ("a", "b"):
        assert name in runs and runs[name].returncode == 0, runs.get(name)
    assert read_rows(tmp_path / "a" / "episodes.csv") == read_rows(out / "episodes.csv")
    alone = tmp_path / "b_headless"
    run = subprocess.run([sys.executable, "-m", "arena_eval.run"] + _suite_args(scenario, SEED + 1, alone),
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert read_rows(tmp_path / "b" / "episodes.csv") == read_rows(alone / "episodes.csv")
    assert read_rows(tmp_path / "b" / "episodes.csv") != read_rows(out / "episodes.csv")  # two suites, not one twice


def _busy_loop() -> None:
    while True:
        pass


def test_lockstep_rows_do_not_change_under_cpu_load(lockstep_run, tmp_path):
    """Load: the same suite with a busy-loop process per core beside it gives the same rows;
    lockstep waits for every answer, so a slow step is late, never different."""
    proc, out, scenario = lockstep_run
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    ctx = multiprocessing.get_context("spawn")
    hogs = [ctx.Process(target=_busy_loop, daemon=True) for _ in range(os.cpu_count() or 1)]
    for hog in hogs:
        hog.start()
    try:
        loaded = run_bringup(_suite_args(scenario, SEED, tmp_path / "loaded"), tmp_path)
    finally:
        for hog in hogs:
            hog.kill()
            hog.join(timeout=5)
    assert loaded.returncode == 0, loaded.stdout[-4000:] + loaded.stderr[-2000:]
    assert read_rows(tmp_path / "loaded" / "episodes.csv") == read_rows(out / "episodes.csv")


def test_real_time_graph_reaches_the_goal(tmp_path):
    """Real-time mode (wall-clock stepping at 2x, latest command applied): the same graph
    drives the robot to the goal of the first episode."""
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "rt"
    proc = run_bringup(["--map", "empty", "--scenario", str(scenario), "--planner", "dwa", "--episodes", "1",
                        "--seed", str(SEED), "--out", str(out), "--real-time-factor", "2"], tmp_path)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    (row,) = read_rows(out / "episodes.csv")
    assert (row["reason"], row["success"]) == ("goal", "1"), row
