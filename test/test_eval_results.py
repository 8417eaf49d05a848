"""Results directory: CSV columns, per-episode fsync'ed rows, resume after a crash, tables."""
import csv
import json

import numpy as np
import pytest

from arena_eval.metrics import EpisodeRecord
from arena_eval.results import (EPISODE_COLUMNS, SUMMARY_COLUMNS, CellKey, ResultsError, ResultsWriter,
                                read_episodes, read_summary)
from arena_eval.tables import long_table, paper_tables

CELLS = [CellKey("dwa", "office", 5, 0.1, 1), CellKey("dwa", "office", 10, 0.2, 1),
         CellKey("dwa", "maps/x/map.yaml", 5, 0.3, 1)]
N = 4


def record(cell_i: int, k: int) -> EpisodeRecord:
    """A deterministic fake episode: cell 1 fails every other episode, cell 2 never succeeds."""
    fail = (cell_i == 1 and k % 2) or cell_i == 2
    t = np.arange(5) * 0.1 + 37.0  # absolute sim time: the file stores it from the episode start
    traj = np.stack([t, t, t * 0 + k, t * 0], axis=1)
    return EpisodeRecord(episode=k, reason="timeout" if fail else "goal", success=not fail,
                         time_s=180.0 if fail else 30.0 + k + cell_i / 3, path_m=10.0 + 0.1234 * k,
                         collisions=k % 3, replans=k, stamp=10**9 * (k + 1), start=(0.0, 0.0, 0.0), goal=(5.0, 5.0),
                         trajectory=traj, collision_positions=np.array([[1.0, 2.0]] * (k % 3)).reshape(-1, 2))


def run_all(out, order=None, resume=False, stop_after=None):
    w = ResultsWriter(out, CELLS, resume=resume)
    tasks = order or [(i, k) for i in range(len(CELLS)) for k in range(N)]
    for n, (i, k) in enumerate(tasks):
        if stop_after is not None and n == stop_after:
            w.close()
            return None
        if not w.done(CELLS[i], k):
            w.write(CELLS[i], record(i, k))
    return w.finish()


def files(d):
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_columns_rows_and_summary(tmp_path):
    summaries = run_all(tmp_path)
    with open(tmp_path / "episodes.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == EPISODE_COLUMNS == ("planner", "map", "obstacles", "speed", "seed", "episode", "reason",
                                                 "success", "time_s", "path_m", "collisions", "replans")
    assert len(rows) == 1 + len(CELLS) * N
    assert rows[1] == ["dwa", "office", "5", "0.1", "1", "0", "goal", "1", "30.00", "10.000", "0", "0"]
    with open(tmp_path / "summary.csv", newline="") as f:
        srows = list(csv.reader(f))
    assert tuple(srows[0]) == SUMMARY_COLUMNS
    assert srows[2] == ["dwa", "office", "10", "0.2", "4", "50.0", "31.33", "10.123", "3", "1.50"]
    assert srows[3][5:8] == ["0.0", "", ""]  # nothing succeeded: no mean time or path
    s = read_summary(tmp_path / "summary.csv")
    assert s[1]["time_s"] == pytest.approx(31.33) and np.isnan(s[2]["time_s"]) and summaries[1].collisions == 3
    traj = json.loads((tmp_path / "trajectories" / f"{CELLS[0].slug}_ep2.json").read_text())
    assert traj["trajectory"][0] == [0.0, 37.0, 2.0, 0.0] and traj["trajectory"][1][0] == 0.1
    assert traj["collision_positions"] == [[1.0, 2.0], [1.0, 2.0]] and traj["goal"] == [5.0, 5.0]
    assert len(list((tmp_path / "trajectories").iterdir())) == len(CELLS) * N
    assert "/" not in CELLS[2].slug and CELLS[2].slug.startswith("dwa_x-")


def test_each_episode_is_on_disk_as_soon_as_it_is_written(tmp_path):
    w = ResultsWriter(tmp_path, CELLS)
    w.write(CELLS[0], record(0, 0))
    w.write(CELLS[0], record(0, 1))
    assert len(read_episodes(tmp_path / "episodes.csv")) == 2  # before finish or close
    w.close()


def test_resume_after_interruption_gives_identical_files(tmp_path):
    ref = tmp_path / "ref"
    run_all(ref)
    cut = tmp_path / "cut"
    run_all(cut, stop_after=6)
    assert not (cut / "summary.csv").exists()
    with pytest.raises(ResultsError, match="holds 6 episodes: pass --resume"):
        ResultsWriter(cut, CELLS)  # never overwrites silently
    run_all(cut, resume=True)
    assert files(cut) == files(ref)


def test_resume_cuts_a_truncated_last_line(tmp_path):
    ref = tmp_path / "ref"
    run_all(ref)
    crash = tmp_path / "crash"
    run_all(crash, stop_after=5)
    with open(crash / "episodes.csv", "a") as f:
        f.write("dwa,office,10,0.2,1,1,goa")  # the crash cut the row of episode 1 short
    w = ResultsWriter(crash, CELLS, resume=True)
    assert w.finished == 5 and not w.done(CELLS[1], 1)
    w.close()
    run_all(crash, resume=True)
    assert files(crash) == files(ref)


def test_out_of_order_episodes_are_sorted_into_plan_order(tmp_path):
    ref = tmp_path / "ref"
    run_all(ref)
    tasks = [(i, k) for i in range(len(CELLS)) for k in range(N)]
    shuffled = [tasks[j] for j in np.random.default_rng(0).permutation(len(tasks))]
    par = tmp_path / "par"
    run_all(par, order=shuffled)
    assert files(par) == files(ref)


def test_resume_refuses_rows_of_another_run(tmp_path):
    run_all(tmp_path)
    with pytest.raises(ResultsError, match="another run"):
        ResultsWriter(tmp_path, [CellKey("mpc", "office", 5, 0.1, 1)], resume=True)


@pytest.mark.parametrize("content, fragment", [
    ("planner,map\n", "header"),
    (",".join(EPISODE_COLUMNS) + "\ndwa,office,5\n", "line 2 has 3 fields"),
    (",".join(EPISODE_COLUMNS) + "\ndwa,office,five,0.1,1,0,goal,1,30.00,10.000,0,0\n", "line 2 is not a valid"),
])
def test_corrupt_episodes_csv_is_a_one_line_error(tmp_path, content, fragment):
    (tmp_path / "episodes.csv").write_text(content)
    with pytest.raises(ResultsError, match=fragment) as e:
        ResultsWriter(tmp_path, CELLS, resume=True)
    assert "\n" not in str(e.value)


def test_a_garbage_header_is_described_not_printed(tmp_path):
    # Issue 17: a binary episodes.csv was printed as some 300 bytes, escapes included.
    (tmp_path / "episodes.csv").write_bytes(bytes(range(1, 256)) + b"\x1b[31m" * 20 + b"\n")
    with pytest.raises(ResultsError, match="not text") as e:
        ResultsWriter(tmp_path, CELLS, resume=True)
    assert len(str(e.value)) < 300 + len(str(tmp_path)) and "\x1b" not in str(e.value) and str(e.value).isprintable()


def test_tables_show_the_paper_layout(tmp_path):
    run_all(tmp_path)
    s = read_summary(tmp_path / "summary.csv")
    text = paper_tables(s)
    lines = text.splitlines()
    assert lines[0] == "**office** (4 episodes per cell)"
    assert lines[2].startswith("| v_obs | Planner | 5 obst.: Time [s] | Path [m] | Coll. | Succ. [%] | 10 obst.: Time [s]")
    assert "| 0.1 m/s | dwa | 31.5 | 10.19 | 3 | 100.0 | - | - | - | - |" in lines
    assert "| 0.2 m/s | dwa | - | - | - | - | 31.3 | 10.12 | 3 | 50.0 |" in lines
    long = long_table(s).splitlines()
    assert len(long) == 2 + len(CELLS)
    assert long[4] == "| dwa | maps/x/map.yaml | 5 | 0.3 | 4 | - | - | 3 | 0.0 | 1.50 |"


def test_compare_table_sets_two_runs_side_by_side(tmp_path):
    from arena_eval.tables import compare_table
    run_all(tmp_path)
    s = read_summary(tmp_path / "summary.csv")
    lines = compare_table(s, s[:2], "horizon", "subsample").splitlines()
    assert lines[0].startswith("| Planner | Map | Obst. | v_obs | horizon: Succ. [%] |")
    assert len(lines) == 2 + 2 + 1  # header, rule, the 2 common cells, overall
    # overall: 6 of 8 episodes succeeded; time weighted by successes; replans by episodes
    assert lines[-1] == "| **all** |  |  |  | 75.0 | 31.4 | 6 | 1.50 | 75.0 | 31.4 | 6 | 1.50 |"


def test_a_header_only_file_needs_no_resume_and_a_bad_summary_is_one_line(tmp_path):
    (tmp_path / "episodes.csv").write_text(",".join(EPISODE_COLUMNS) + "\n")
    ResultsWriter(tmp_path, CELLS).close()  # a run that crashed before its first episode
    (tmp_path / "summary.csv").write_text(",".join(SUMMARY_COLUMNS) + "\ndwa,office,5,fast,1,1,1,1,1,1\n")
    with pytest.raises(ResultsError, match="line 2 is not a valid summary row"):
        read_summary(tmp_path / "summary.csv")


def _as_planner(src, dst, planner):
    """A copy of results directory ``src`` whose rows belong to ``planner`` instead of dwa."""
    dst.mkdir()
    for name in ("summary.csv", "episodes.csv"):
        lines = (src / name).read_text().splitlines()
        (dst / name).write_text("\n".join([lines[0]] + [planner + ln[3:] for ln in lines[1:]]) + "\n")
    (dst / "trajectories").mkdir()
    for f in (src / "trajectories").glob("dwa_*.json"):
        (dst / "trajectories" / (planner + f.name[3:])).write_text(f.read_text().replace('"dwa"', f'"{planner}"'))


def test_tables_merge_several_results_directories_and_refuse_a_cell_twice(tmp_path, capsys):
    from arena_eval import tables
    from arena_eval.results import merged_summaries
    a = tmp_path / "a"
    a.mkdir()
    run_all(a)
    _as_planner(a, tmp_path / "b", "mpc")
    merged = merged_summaries([read_summary(a / "summary.csv"), read_summary(tmp_path / "b" / "summary.csv")], "ab")
    assert [r["planner"] for r in merged] == ["dwa"] * len(CELLS) + ["mpc"] * len(CELLS)
    assert tables.main([str(a), str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert "| 0.1 m/s | dwa | 31.5 | 10.19 | 3 | 100.0 |" in out and "|  | mpc | 31.5 | 10.19 | 3 | 100.0 |" in out
    assert tables.main([str(a), str(a)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is in both" in err


def test_overall_table_totals_each_planner_and_its_success_per_map(tmp_path, capsys):
    from arena_eval import tables
    a = tmp_path / "a"
    a.mkdir()
    run_all(a)
    _as_planner(a, tmp_path / "b", "mpc")
    assert tables.main([str(a), str(tmp_path / "b"), "--overall"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "| Planner | Episodes | Succ. [%] | Time [s] | Coll. | Replans | office: Succ. [%] | maps/x/map.yaml: Succ. [%] |"
    # 6 of 12 episodes succeed (4 + 2 on office, none on the other map); time weighted by successes
    assert lines[2] == "| dwa | 12 | 50.0 | 31.4 | 9 | 1.50 | 75.0 | 0.0 |"
    assert lines[3].startswith("| mpc | 12 | 50.0 |") and len(lines) == 4
