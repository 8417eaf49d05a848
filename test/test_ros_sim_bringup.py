"""python -m arena_sim.bringup: bad options, a suite with --planner none and a test command node,
Ctrl-C, and a dead node named."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from arena_eval.drill import BringupProcess, gone
from arena_sim import bringup
from ros_sim_harness import Harness, Peer, fresh_domain_id, short_scenario, wait_for

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("args, match", [
    (["--map", "nosuchmap"], "nosuchmap"),
    (["--map", "\x1b[31mred"], "map '\\x1b[31mred'"),  # an escape sequence is shown, not acted on
    (["--planner", "nosuch"], "--planner 'nosuch' is not a registered local planner"),
    (["--episodes", "0"], "--episodes = 0 must be >= 1"),
    (["--seed", "-3"], "--seed = -3 must be >= 0"),
    (["--speed", "-1"], "--speed = -1.0 must be in"),
    (["--domain-id", "500"], "--domain-id = 500 must be in"),
    (["--real-time-factor", "0"], "--real-time-factor = 0.0 must be in"),
    (["--resume"], "--resume needs --out"),
    (["--scenario", "/nonexistent/scenario.yaml"], "scenario.yaml"),
    (["--planner-param", "model_path"], "expected KEY=VALUE"),
    (["--planner", "drl", "--planner-param", "warp_factor=9"], "warp_factor"),
    (["--planner", "none", "--planner-param", "num_threads=2"], "--planner-param needs a --planner"),
    (["--planner", "drl", "--planner-param", "model_path=/nonexistent/model.pt"], "/nonexistent/model.pt"),
])
def test_bad_options_are_one_line_errors(capsys, tmp_path, args, match):
    rc = bringup.main(args + ["--out", str(tmp_path / "out")] if "--resume" not in args else args)
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error:") and match in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing was started


@pytest.mark.parametrize("file, line, match", [
    ("waypoint.yaml", "    d_ahead: far\n", "key 'd_ahead' = 'far' must be of type float"),
    ("waypoint.yaml", "    answer_cache: 2.5\n", "key 'answer_cache' = 2.5 must be of type int"),
    ("global_planner.yaml", "    smoothing: 3\n", "key 'smoothing' = 3 must be of type bool"),
    ("global_planner.yaml", "    robot_params: /nonexistent/robot.yaml\n", "/nonexistent/robot.yaml"),
    ("evaluator.yaml", "    colour: red\n", "unknown key 'colour'"),
    ("simulator_node.yaml", "    resend_s: soon\n", "key 'resend_s' = 'soon' must be of type float"),
    ("simulator_node.yaml", "    reset_services: []\n", "empty list"),
    ("dwa.yaml", "    v_samples: -1\n", "key 'v_samples' = -1 out of range"),
])
def test_bad_parameter_files_are_refused_before_any_node_starts(capsys, tmp_path, monkeypatch, file, line, match):
    # A copy of params/ with one line added to one file's section (a later duplicate key wins in YAML).
    params = tmp_path / "params"
    params.mkdir()
    for f in (ROOT / "params").glob("*.yaml"):
        (params / f.name).write_text(f.read_text() + (line if f.name == file else ""))
    monkeypatch.setattr(bringup, "PARAMS_DIR", params)
    monkeypatch.setattr(bringup.Launcher, "start", lambda *a: pytest.fail("a node was started"))
    rc = bringup.main(["--map", "empty", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("error:") and match in err and err.count("\n") == 1 and "Traceback" not in err
    assert file in err or match.startswith("/nonexistent")  # the file is named
    assert not (tmp_path / "out").exists()


def test_preflight_reads_the_shipped_files_as_the_nodes_do(tmp_path):
    args = bringup.build_parser().parse_args(["--map", "empty", "--planner", "drl", "--out", str(tmp_path)])
    bringup.preflight(bringup.plan_nodes(args, 3, 0.1))  # no error for the shipped files and the launcher's -p


def test_unknown_option_and_existing_results(capsys, tmp_path):
    with pytest.raises(SystemExit) as e:
        bringup.main(["--bogus"])
    assert e.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1
    out = tmp_path / "old"
    out.mkdir()
    from arena_eval.results import EPISODE_COLUMNS
    row = ["dwa", "empty", "0", "0.0", "1", "0"] + ["0"] * (len(EPISODE_COLUMNS) - 6)
    (out / "episodes.csv").write_text(",".join(EPISODE_COLUMNS) + "\n" + ",".join(row) + "\n")
    rc = bringup.main(["--map", "empty", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "already holds results" in err and "--resume" in err


def test_resume_passes_the_cells_finished_episodes_to_the_simulator(tmp_path, capsys):
    from arena_eval.results import EPISODE_COLUMNS
    out = tmp_path / "run"
    out.mkdir()

    def row(planner, episode):
        return ",".join([planner, "empty", "3", "0.1", "4", str(episode), "goal", "1", "9.00", "2.000", "0", "0"])
    # Episodes 0 and 2 of this cell, one of another planner's cell, and a cut last line (a crash).
    (out / "episodes.csv").write_text("\n".join([",".join(EPISODE_COLUMNS), row("dwa", 2), row("mpc", 1),
                                                 row("dwa", 0), row("dwa", 1)[:-3]]))
    args = bringup.build_parser().parse_args(["--map", "empty", "--planner", "dwa", "--obstacles", "3", "--speed",
                                              "0.1", "--seed", "4", "--episodes", "3", "--out", str(out), "--resume"])
    sim = bringup.plan_nodes(args, 3, 0.1)[0]
    assert sim.name == "simulator" and sim.params["skip_episodes"] == [0, 2]
    args.resume = False  # without --resume nothing is skipped (the empty list is left out: rclpy cannot type it)
    assert "skip_episodes" not in bringup.plan_nodes(args, 3, 0.1)[0].params
    args.resume, args.episodes = True, 1  # indices beyond --episodes are not passed
    assert bringup.plan_nodes(args, 3, 0.1)[0].params["skip_episodes"] == [0]
    (out / "episodes.csv").write_text("planner,nonsense\n")
    rc = bringup.main(["--map", "empty", "--out", str(out), "--resume"])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error:") and "episodes.csv" in err and err.count("\n") == 1


def test_planner_params_reach_the_local_planner_node(tmp_path):
    args = bringup.build_parser().parse_args(["--map", "empty", "--planner", "drl", "--planner-param",
                                              "model_path=runs/x/model.pt", "--planner-param", "num_threads=2"])
    node = [n for n in bringup.plan_nodes(args, 3, 0.1) if n.name == "local_planner"][0]
    assert node.params["model_path"] == "runs/x/model.pt" and node.params["num_threads"] == 2
    cmd = bringup.node_command(node)
    assert 'model_path:="runs/x/model.pt"' in cmd and "num_threads:=2" in cmd


def test_parameter_values_stay_typed():
    assert bringup._ros_value("123") == '"123"'
    assert bringup._ros_value(["/a/reset", "/b/reset"]) == '["/a/reset", "/b/reset"]'
    assert bringup._ros_value(True) == "true" and bringup._ros_value(0.2) == "0.2" and bringup._ros_value(-1) == "-1"


class Bringup(BringupProcess):
    """``python -m arena_sim.bringup --out TMP/run ARGS`` in a fresh domain, its output collected."""

    def __init__(self, tmp_path: Path, *args: str):
        self.out = tmp_path / "run"
        super().__init__(["--out", str(self.out), *args], fresh_domain_id(),
                         env=dict(os.environ, ROS_LOG_DIR=str(tmp_path / "ros_log")))

    def wait(self, timeout: float) -> int:
        rc = super().wait(timeout)
        if rc is None:
            raise AssertionError(f"bringup did not finish in {timeout} s:\n{''.join(self.lines[-30:])}")
        return rc


def test_planner_none_runs_a_suite_driven_by_a_user_node(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    run = Bringup(tmp_path, "--map", "empty", "--scenario", str(short_scenario(tmp_path)), "--planner", "none",
                  "--episodes", "2")
    h = Harness(run.domain_id)
    try:
        # The user's node: answer every /odom with a TwistStamped carrying the /odom's stamp.
        h.add(Peer(h.context, name="my_driver", listen=("/odom",), command=(0.3, 0.0)))
        rc = run.wait(timeout=240)
    finally:
        h.close()
    text = "".join(run.lines)
    assert rc == 0, text[-3000:] + run.err
    assert f"results: {run.out}/" in text and f"logs:    {run.out / 'logs'}/" in text
    assert "suite finished" in text
    pids = run.pids()
    assert set(pids) == {"simulator", "global_planner", "waypoint_generator", "evaluator"}  # no local_planner
    assert all(gone(p) for p in pids.values())
    from arena_eval.results import read_episodes
    rows = read_episodes(run.out / "episodes.csv")
    assert [r["episode"] for r in rows] == ["0", "1"] and all(r["reason"] == "goal" for r in rows)
    assert (run.out / "summary.csv").is_file()
    logs = run.out / "logs"
    assert (logs / "simulator.log").read_text().count("episode") >= 2
    # rclpy's own log files go to the run folder too (ROS_LOG_DIR).
    assert [p for p in logs.rglob("*") if p.is_file() and p.name not in
            {f"{n}.log" for n in pids}], "no rclpy log file under OUT/logs"


def test_ctrl_c_stops_every_node(tmp_path):
    run = Bringup(tmp_path, "--map", "empty", "--scenario", str(short_scenario(tmp_path)), "--planner", "none")
    wait_for(lambda: run.has("[simulator]") and len(run.pids()) == 4, 120, "the nodes to start")
    t0 = time.monotonic()
    run.proc.send_signal(signal.SIGINT)
    rc = run.wait(timeout=60)
    assert rc == 130, run.err
    assert time.monotonic() - t0 < 30
    assert "interrupted" in run.err
    assert all(gone(p) for p in run.pids().values())


def test_a_dead_node_is_named_and_the_rest_stopped(tmp_path):
    run = Bringup(tmp_path, "--map", "empty", "--scenario", str(short_scenario(tmp_path)), "--planner", "none")
    wait_for(lambda: len(run.pids()) == 4, 120, "the nodes to start")
    os.kill(run.pids()["waypoint_generator"], signal.SIGKILL)
    rc = run.wait(timeout=60)
    assert rc == 1
    assert "node 'waypoint_generator' was killed by signal 9 (log:" in run.err
    assert all(gone(p) for p in run.pids().values())


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGHUP])
def test_the_launchers_death_or_hangup_stops_every_node(tmp_path, sig):
    # kill -9 of the launcher (its handlers never run) or a closed terminal (SIGHUP): no node
    # may be left running (issue 17). The nodes die with their parent (PR_SET_PDEATHSIG).
    run = Bringup(tmp_path, "--map", "empty", "--scenario", str(short_scenario(tmp_path)), "--planner", "none")
    wait_for(lambda: run.has("[simulator]") and len(run.pids()) == 4, 120, "the nodes to start")
    pids = run.pids()
    run.proc.send_signal(sig)
    run.proc.wait(timeout=60)
    wait_for(lambda: all(gone(p) for p in pids.values()), 30, "every node to stop")


def _catches_sighup(pid: int) -> bool:
    with open(f"/proc/{pid}/status") as f:
        caught = next(int(ln.split()[1], 16) for ln in f if ln.startswith("SigCgt:"))
    return bool(caught & (1 << (signal.SIGHUP - 1)))


def test_a_node_stopped_during_its_imports_prints_no_traceback():
    # Ctrl-C while the node is still importing (issue 17: five tracebacks from import code).
    # node_start's handlers are in once the process catches SIGHUP (Python itself does not).
    p = subprocess.Popen([sys.executable, "-m", "arena_sim.node_start", "arena_sim.node"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    wait_for(lambda: p.poll() is not None or _catches_sighup(p.pid), 30, "node_start's handlers")
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    # 130: stopped during the imports; 0: the node's own loop had started and stopped cleanly.
    assert "Traceback" not in err and p.returncode in (128 + signal.SIGINT, 0), (p.returncode, err)


def test_resume_with_nothing_left_and_no_driver_finishes_at_once(tmp_path):
    # Issue 17: `--planner none --resume` with every episode written waited 60 s for a user's
    # node that nothing needed, then failed.
    from arena_eval.results import EPISODE_COLUMNS
    out = tmp_path / "run"
    out.mkdir()
    row = ",".join(["none", "empty", "0", "0.0", "0", "0", "goal", "1", "5.00", "1.500", "0", "0"])
    (out / "episodes.csv").write_text(",".join(EPISODE_COLUMNS) + "\n" + row + "\n")
    run = Bringup(tmp_path, "--map", "empty", "--scenario", str(short_scenario(tmp_path)), "--planner", "none",
                  "--episodes", "1", "--seed", "0", "--resume")
    rc = run.wait(timeout=55)  # under the simulator's 60 s wait for a /cmd_vel publisher
    assert rc == 0, "".join(run.lines[-20:]) + run.err
    assert "suite finished" in "".join(run.lines)
    assert (out / "summary.csv").is_file()


def test_a_node_started_with_arena_profile_dir_writes_its_cpu_profile(tmp_path):
    import pstats
    env = dict(os.environ, ARENA_PROFILE_DIR=str(tmp_path / "prof"))
    run = subprocess.run([sys.executable, "-m", "arena_sim.node_start", "json.tool", "--help"], env=env,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr  # the module's own exit code, after the profile is written
    stats = pstats.Stats(str(tmp_path / "prof" / "json.tool.prof"))
    assert any(name == "main" and path.endswith("tool.py") for path, _, name in stats.stats)
