"""Command lines of the evaluator: bad input is one line on stderr and exit code 2, no traceback."""
import subprocess
import sys

import pytest

from arena_eval import plots, run, suite, tables
from arena_sim.params import REPO_ROOT


def one_line_error(capsys, fragment):
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and "\x1b" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("error: ") and fragment in err, err
    return err


BASE = ["--episodes", "1", "--obstacles", "1", "--speed", "0.1"]


@pytest.mark.parametrize("argv, fragment", [
    (["--map", "atlantis", "--planner", "dwa"] + BASE, "map 'atlantis'"),
    (["--map", "/nonexistent/map.yaml", "--planner", "dwa"] + BASE, "/nonexistent/map.yaml"),
    (["--map", "empty", "--planner", "warp_drive"] + BASE, "unknown planner 'warp_drive'"),
    (["--map", "empty", "--planner", "dwa", "--scenario", "/nonexistent.yaml"], "/nonexistent.yaml"),
    (["--map", "empty", "--planner", "dwa", "--episodes", "0"], "--episodes = 0"),
    (["--map", "empty", "--planner", "dwa", "--speed", "-1"], "--speed = -1"),
    (["--map", "empty", "--planner", "dwa", "--obstacles", "ten"], "invalid int value: 'ten'"),
    (["--map", "empty", "--planner", "dwa", "--waypoint-mode", "psychic"], "invalid choice: 'psychic'"),
    (["--map", "empty", "--planner", "dwa", "--planner-param", "max_speed"] + BASE, "expected KEY=VALUE"),
    (["--map", "empty", "--planner", "dwa", "--planner-param", "warp_factor=9"] + BASE, "warp_factor"),
    (["--map", "empty", "--planner", "drl", "--planner-param", "model_path=/nonexistent/model.pt"] + BASE,
     "/nonexistent/model.pt: DRL model file not found"),
    (["--map", "empty", "--planner", "drl", "--planner-param", "num_threads=[1"] + BASE, "not a YAML scalar"),
    (["--map", "empty", "--planner", "dwa", "--global-planner-param", "obstacle_layer"] + BASE,
     "expected KEY=VALUE (a key of params/global_planner.yaml)"),
    (["--map", "empty", "--planner", "dwa", "--global-planner-param", "warp=1"] + BASE, "unknown key 'warp'"),
    (["--map", "empty", "--planner", "dwa", "--global-planner-param", "obstacle_layer=maybe"] + BASE, "type bool"),
    (["--map", "empty", "--planner", "dwa", "--waypoint-param", "d_ahead=-3"] + BASE, "'d_ahead' = -3 out of range"),
    (["--map", "empty", "--planner", "dwa", "--waypoint-param", "mode=subsample", "--waypoint-mode", "spatial_horizon"]
     + BASE, "waypoint mode given twice"),
    (["--map", "empty", "--planner", "dwa", "--resume"], "--resume needs --out"),
    (["--planner", "dwa"], "--map"),
    (["--map", "\x1b[31mred", "--planner", "dwa"], "map '\\x1b[31mred'"),  # shown, not acted on
])
def test_run_bad_input(capsys, argv, fragment):
    with pytest.raises(SystemExit) as e:
        raise SystemExit(run.main(argv))
    assert e.value.code == 2
    one_line_error(capsys, fragment)


@pytest.mark.parametrize("text, fragment", [
    ("name: [unclosed\n", "not valid YAML"),
    ("name: s\nstart: [1.0, 2.0, 0.0]\ngoal: [20.0, 20.0]\nobstacles: [{count: -3}]\n", "count"),
    ("name: s\nstart: [-5.0, 2.0, 0.0]\ngoal: [20.0, 20.0]\n", "start"),
    ("name: s\nstart: random\ngoal: random\nteleport: true\n", "teleport"),
    ("name: \"\x1b[2Jboom\"\n", "unacceptable character"),  # PyYAML's message has two lines
])
def test_run_bad_scenario(tmp_path, capsys, text, fragment):
    f = tmp_path / "bad_scenario.yaml"
    f.write_text(text)
    assert run.main(["--map", "empty", "--planner", "dwa", "--scenario", str(f), "--episodes", "1"]) == 2
    assert fragment in one_line_error(capsys, "bad_scenario.yaml")


@pytest.mark.parametrize("text, fragment", [
    ("suite:\n  ros__parameters:\n    maps: [empty]\n    speeds: [0.1]\n    warp: 9\n", "unknown key 'warp'"),
    ("suite:\n  ros__parameters:\n    episodes: 0\n", "'episodes' = 0 out of range"),
    ("suite:\n  ros__parameters:\n    obstacles: [5, 5]\n", "lists a value twice"),
    ("suite:\n  ros__parameters:\n    planners: []\n", "at least one value"),
    ("suite:\n  ros__parameters:\n    waypoint_mode: psychic\n", "'waypoint_mode'"),
    ("suite:\n  ros__parameters:\n    maps: [empty]\n    obstacles: [1]\n    speeds: [0.1]\n    planners: [nope]\n",
     "unknown planner 'nope'"),
    ("suite:\n  ros__parameters:\n    maps: [atlantis]\n    obstacles: [1]\n    speeds: [0.1]\n", "map 'atlantis'"),
    ("ros__parameters: {}\n", "'suite'"),
])
def test_suite_bad_input(tmp_path, capsys, text, fragment):
    f = tmp_path / "suite.yaml"
    f.write_text(text)
    assert suite.main(["--suite", str(f), "--out", str(tmp_path / "out")]) == 2
    one_line_error(capsys, fragment)
    assert not (tmp_path / "out" / "episodes.csv").exists()  # nothing written before the check


def test_suite_missing_file_and_bad_jobs(tmp_path, capsys):
    assert suite.main(["--suite", str(tmp_path / "none.yaml"), "--out", str(tmp_path)]) == 2
    one_line_error(capsys, "none.yaml")
    assert suite.main(["--suite", str(tmp_path / "none.yaml"), "--out", str(tmp_path), "--jobs", "0"]) == 2
    one_line_error(capsys, "--jobs = 0")


def test_tables_and_plots_need_a_results_directory(tmp_path, capsys):
    assert tables.main([str(tmp_path)]) == 2
    one_line_error(capsys, "summary.csv")
    assert plots.main([str(tmp_path)]) == 2
    one_line_error(capsys, "episodes.csv")


def test_shipped_suites_load():
    quick = suite.SuiteParams.load(REPO_ROOT / "params" / "suite_dwa_quick.yaml")
    paper = suite.SuiteParams.load(REPO_ROOT / "params" / "suite_paper.yaml")
    sub = suite.SuiteParams.load(REPO_ROOT / "params" / "suite_dwa_subsample.yaml")
    assert (quick.maps, quick.obstacles, quick.speeds, quick.planners, quick.episodes) == (
        ("office", "empty"), (5, 10, 20), (0.1, 0.2, 0.3), ("dwa",), 20)
    assert paper.episodes == 100 and "dwa" in paper.planners and sub.waypoint_mode == "subsample"
    # Planners share cell indices (seeds); the index is the scenario's place in the grid.
    cells = suite.grid(paper)
    assert len(cells) == 18 * len(paper.planners)
    by_scenario = {}
    for c in cells:
        by_scenario.setdefault((c.map, c.obstacles, c.speed), set()).add(c.cell_index)
    assert all(len(v) == 1 for v in by_scenario.values())
    assert sorted(i for v in by_scenario.values() for i in v) == list(range(18))
    assert [(c.map, c.obstacles, c.speed, c.cell_index) for c in suite.grid(quick)] == [
        (c.map, c.obstacles, c.speed, c.cell_index) for c in cells if c.planner == "dwa"]
    assert [c.cell_index for c in suite.grid(sub)] == [c.cell_index for c in suite.grid(quick)]
    # The other planners' quick grids meet exactly DWA's episodes.
    for name, planners in (("suite_mpc_teb_quick.yaml", ("mpc", "teb")), ("suite_drl_quick.yaml", ("drl",))):
        other = suite.SuiteParams.load(REPO_ROOT / "params" / name)
        assert other.planners == planners and (other.seed, other.episodes) == (quick.seed, quick.episodes)
        assert sorted({(c.map, c.obstacles, c.speed, c.cell_index) for c in suite.grid(other)}) == sorted(
            (c.map, c.obstacles, c.speed, c.cell_index) for c in suite.grid(quick))
    # The final table's two suites are the paper grid's planners, seed and episodes, split.
    finals = [suite.SuiteParams.load(REPO_ROOT / "params" / f"suite_final_{k}.yaml") for k in ("conventional", "drl")]
    assert sum((f.planners for f in finals), ()) == paper.planners
    for f in finals:
        assert (f.maps, f.obstacles, f.speeds, f.seed, f.episodes) == (
            paper.maps, paper.obstacles, paper.speeds, paper.seed, paper.episodes)
    assert paper.seed not in (1, 2, 3, 4, 100, 200, 20261213)  # a seed never used before (calibration 100, tuning 200)
    sub_final = suite.SuiteParams.load(REPO_ROOT / "params" / "suite_final_dwa_subsample.yaml")
    assert (sub_final.planners, sub_final.waypoint_mode, sub_final.seed) == (("dwa",), "subsample", paper.seed)
    assert [c.cell_index for c in suite.grid(sub_final)] == [c.cell_index for c in suite.grid(finals[0])
                                                             if c.planner == "dwa"]


def test_no_traceback_from_the_real_entry_point():
    p = subprocess.run([sys.executable, "-m", "arena_eval.run", "--map", "atlantis", "--planner", "dwa"],
                       capture_output=True, text=True, cwd=REPO_ROOT, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [p.stderr.strip()] and "Traceback" not in p.stderr


class _Writer:
    finished = 4

    def __init__(self):
        self.closed = False

    def close(self):
        self.closed = True


def test_a_stopped_run_closes_its_writer_and_says_why(capsys, tmp_path):
    from arena_eval import cli
    from arena_sim.errors import ConfigError
    w = _Writer()
    assert cli.stopped(ConfigError("--speed = -1 must be >= 0"), tmp_path, w) == 2 and w.closed
    one_line_error(capsys, "--speed = -1")
    w = _Writer()
    assert cli.stopped(KeyboardInterrupt(), tmp_path, w) == 130 and w.closed
    err = capsys.readouterr().err
    assert f"4 finished episodes are in {tmp_path}/episodes.csv" in err and "--resume" in err
    assert cli.stopped(KeyboardInterrupt(), None, None) == 130
    assert "nothing was kept" in capsys.readouterr().err


def test_planner_param_evaluates_a_given_model_file(tmp_path):
    from arena_planners.drl.planner import DEFAULT_MODEL

    args = ["--map", "empty", "--planner", "drl", "--obstacles", "2", "--speed", "0.1", "--episodes", "1"]
    assert run.main(args + ["--out", str(tmp_path / "default")]) == 0
    assert run.main(args + ["--planner-param", f"model_path={DEFAULT_MODEL}", "--out", str(tmp_path / "given")]) == 0
    rows = [(tmp_path / d / "episodes.csv").read_text() for d in ("default", "given")]
    assert rows[0] == rows[1] and rows[0].count("\n") == 2


def test_planner_param_reaches_the_planner():
    from arena_eval.cell import CellRunner, CellSpec
    from arena_sim.params import parse_param_overrides

    spec = CellSpec("drl", "empty", 1, 0.1, 1, planner_params=parse_param_overrides(["num_threads=2"]))
    assert CellRunner(spec).local_planner.params.num_threads == 2
    from arena_planners.base import load_planner_params
    assert load_planner_params("mpc", overrides=dict(parse_param_overrides(["tol=1e-4"]))).tol == 1e-4


def test_global_planner_and_waypoint_overrides_reach_the_cores():
    from arena_eval.cell import CellRunner, CellSpec
    spec = CellSpec(planner="dwa", map="empty", obstacles=1, speed=0.1, seed=1,
                    global_planner_params=(("obstacle_layer", False), ("inflation_margin", 0.2)),
                    waypoint_params=(("d_ahead", 2.0), ("mode", "subsample")))
    runner = CellRunner(spec)
    assert runner.global_planner.params.obstacle_layer is False and runner.global_planner.params.inflation_margin == 0.2
    assert runner.waypoint.params.d_ahead == 2.0 and runner.waypoint.params.mode == "subsample"
    plain = CellRunner(CellSpec(planner="dwa", map="empty", obstacles=1, speed=0.1, seed=1))
    assert plain.global_planner.params.obstacle_layer is True and plain.waypoint.params.d_ahead == 1.55
