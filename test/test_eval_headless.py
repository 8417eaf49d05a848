"""Headless runner end to end: sim + A* + waypoint + DWA through the codec, results files, resume,
Ctrl-C, parallel suite, plots. Small episodes on the empty map (a few slow obstacles)."""
import os
import signal
import subprocess
import sys
import time

import pytest

from arena_eval import plots, run, suite
from arena_eval.results import read_episodes
from arena_sim.errors import ArenaError
from arena_sim.params import REPO_ROOT

# 6 m across the empty map while one obstacle crosses the straight line between start and goal.
SCENARIO = """
name: test_crossing
start: [8.0, 12.5, 0.0]
goal: [14.0, 12.5]
obstacles:
- {count: 1, radius: 0.25, speed: 0.2, motion: waypoints, waypoints: [[11.0, 9.0], [11.0, 16.0]], mode: yoyo,
   jitter: 1.5}
"""


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    f = tmp_path_factory.mktemp("scenario") / "crossing.yaml"
    f.write_text(SCENARIO)
    return ["--map", "empty", "--planner", "dwa", "--scenario", str(f), "--seed", "3"]


def files(d):
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*"))
            if p.is_file() and "plots" not in p.parts}


@pytest.fixture(scope="module")
def reference(tmp_path_factory, cell):
    """An uninterrupted 3-episode run."""
    out = tmp_path_factory.mktemp("ref")
    assert run.main(cell + ["--episodes", "3", "--out", str(out)]) == 0
    return out


def test_headless_run_reaches_the_goal_and_writes_results(reference, capsys):
    rows = read_episodes(reference / "episodes.csv")
    assert [r["episode"] for r in rows] == ["0", "1", "2"]
    # obstacles and speed columns come from the scenario file
    assert all((r["planner"], r["map"], r["obstacles"], r["speed"]) == ("dwa", "empty", "1", "0.2") for r in rows)
    assert sum(r["success"] == "1" for r in rows) >= 2, rows
    ok = [r for r in rows if r["success"] == "1"]
    assert all(r["reason"] == "goal" and 5.5 <= float(r["path_m"]) < 15.0 and float(r["time_s"]) < 60 for r in ok)
    assert len(list((reference / "trajectories").glob("*.json"))) == 3
    summary = (reference / "summary.csv").read_text().splitlines()
    assert len(summary) == 2 and summary[1].startswith("dwa,empty,1,0.2,3,")


def test_resume_after_a_crash_gives_the_same_files(reference, cell, tmp_path):
    assert run.main(cell + ["--episodes", "2", "--out", str(tmp_path)]) == 0
    csv_path = tmp_path / "episodes.csv"
    data = csv_path.read_bytes()
    csv_path.write_bytes(data[:-7])  # the crash cut the last row short
    (tmp_path / "summary.csv").unlink()
    assert run.main(cell + ["--episodes", "3", "--out", str(tmp_path), "--resume"]) == 0
    assert files(tmp_path) == files(reference)


def test_without_codec_round_trip_the_loop_still_runs(reference, cell):
    from arena_eval.cell import CellRunner, CellSpec
    spec = CellSpec("dwa", "empty", None, None, 3, scenario=cell[cell.index("--scenario") + 1], wire="none")
    rec = CellRunner(spec).run(0)
    ref = read_episodes(reference / "episodes.csv")[0]
    assert rec.reason == ref["reason"]  # same episode; rounding may move the numbers slightly


def test_ctrl_c_keeps_finished_episodes_and_exits_130(cell, tmp_path):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "arena_eval.run"] + cell + ["--episodes", "20", "--out", str(tmp_path)],
                         cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    csv_path = tmp_path / "episodes.csv"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and p.poll() is None:
        if csv_path.is_file() and len(read_episodes(csv_path)) >= 1:
            break
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "--resume" in err and "Traceback" not in err
    assert 1 <= len(read_episodes(csv_path)) < 20


def _ctrl_c_inside_a_compiled_call():
    """What numba's dispatcher raises when a Ctrl-C lands inside a compiled call."""
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as interrupt:
        raise SystemError("CPUDispatcher(<function f>) returned a result with an exception set") from interrupt


def test_a_ctrl_c_inside_a_compiled_call_ends_the_run_as_a_ctrl_c(cell, tmp_path, monkeypatch, capsys):
    from arena_eval.cell import CellRunner
    from arena_sim.errors import is_interrupt
    real_run = CellRunner.run

    def run_then_interrupted(self, episode, recording=None):
        if episode == 2:
            _ctrl_c_inside_a_compiled_call()
        return real_run(self, episode, recording)
    monkeypatch.setattr(CellRunner, "run", run_then_interrupted)
    assert run.main(cell + ["--episodes", "5", "--out", str(tmp_path)]) == 130
    err = capsys.readouterr().err
    assert "--resume" in err and "Traceback" not in err
    assert len(read_episodes(tmp_path / "episodes.csv")) == 2
    assert not is_interrupt(SystemError("a bug")) and not is_interrupt(ValueError())  # others stay errors


def test_a_system_error_of_another_cause_is_not_taken_for_a_ctrl_c(cell, tmp_path, monkeypatch):
    from arena_eval.cell import CellRunner

    def broken(self, episode, recording=None):
        raise SystemError("a bug in a compiled call")
    monkeypatch.setattr(CellRunner, "run", broken)
    with pytest.raises(SystemError, match="a bug"):
        run.main(cell + ["--episodes", "2", "--out", str(tmp_path)])


def two_cell_suite(tmp_path, episodes: int):
    """A suite file of DWA on empty with one obstacle at 0.1 and 0.2 m/s, seed 5."""
    f = tmp_path / "suite.yaml"
    f.write_text("suite:\n  ros__parameters:\n    maps: [empty]\n    obstacles: [1]\n    speeds: [0.1, 0.2]\n"
                 f"    planners: [dwa]\n    episodes: {episodes}\n    seed: 5\n")
    return f


def test_parallel_suite_equals_serial_suite_and_plots(tmp_path):
    f = two_cell_suite(tmp_path, episodes=1)
    serial, parallel = tmp_path / "serial", tmp_path / "parallel"
    assert suite.main(["--suite", str(f), "--out", str(serial)]) == 0
    assert suite.main(["--suite", str(f), "--out", str(parallel), "--jobs", "2"]) == 0
    assert files(serial) == files(parallel)
    rows = read_episodes(serial / "episodes.csv")
    assert [(r["speed"], r["episode"]) for r in rows] == [("0.1", "0"), ("0.2", "0")]
    pngs = plots.make_plots(serial)
    names = sorted(p.name for p in pngs)
    assert names == ["fig4_v0.2.png", "metrics_empty.png", "speeds_empty.png", "trajectories_empty_o1_v0.1.png",
                     "trajectories_empty_o1_v0.2.png"]
    assert all(p.stat().st_size > 10_000 for p in pngs)
    # Several directories merge (one planner each); the trajectories come from each one's folder.
    from test_eval_results import _as_planner
    _as_planner(serial, tmp_path / "mpc", "mpc")
    merged = plots.make_plots([serial, tmp_path / "mpc"], tmp_path / "figs")
    assert sorted(p.name for p in merged) == names and all(p.parent == tmp_path / "figs" for p in merged)
    with pytest.raises(ArenaError, match="is in both"):
        plots.make_plots([serial, parallel], tmp_path / "figs2")


def test_a_grid_in_chunks_of_episodes_equals_one_run(tmp_path):
    f = two_cell_suite(tmp_path, episodes=2)
    whole, chunks = tmp_path / "whole", tmp_path / "chunks"
    assert suite.main(["--suite", str(f), "--out", str(whole)]) == 0
    assert suite.main(["--suite", str(f), "--out", str(chunks), "--episodes", "1"]) == 0
    rows = read_episodes(chunks / "episodes.csv")
    assert [(r["speed"], r["episode"]) for r in rows] == [("0.1", "0"), ("0.2", "0")]  # every cell's first
    assert suite.main(["--suite", str(f), "--out", str(chunks), "--resume"]) == 0
    assert files(whole) == files(chunks)
    assert suite.main(["--suite", str(f), "--out", str(chunks), "--episodes", "0"]) == 2


def test_sigterm_stops_a_parallel_suite_and_its_workers(tmp_path):
    f = tmp_path / "suite.yaml"
    f.write_text("suite:\n  ros__parameters:\n    maps: [empty]\n    obstacles: [1]\n    speeds: [0.1]\n"
                 "    planners: [dwa]\n    episodes: 30\n    seed: 5\n")
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "arena_eval.suite", "--suite", str(f), "--out", str(out), "--jobs", "2"],
                         cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    csv_path = out / "episodes.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if csv_path.is_file() and len(read_episodes(csv_path)) >= 1:
            break
        time.sleep(0.2)
    children = open(f"/proc/{p.pid}/task/{p.pid}/children").read().split()
    assert len(children) >= 2  # the workers
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130 and "--resume" in err and "Traceback" not in err, err
    time.sleep(0.5)
    alive = [c for c in children if os.path.exists(f"/proc/{c}") and "spawn_main" in open(f"/proc/{c}/cmdline").read()]
    assert alive == [], alive
    assert 1 <= len(read_episodes(csv_path)) < 30
