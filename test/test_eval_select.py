"""Choosing among DRL model files: every model on the same cell and seeds, resumable CSV, ranking."""
import csv

import torch

from arena_eval.select import COLUMNS, main
from arena_planners.drl.network import ActorCritic, NetworkConfig, save_model
from arena_planners.drl.planner import DEFAULT_MODEL


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_models_run_on_every_seed_a_rerun_skips_finished_rows_and_the_best_ranks_first(tmp_path, capsys):
    torch.manual_seed(0)
    untrained = tmp_path / "untrained.pt"
    save_model(untrained, ActorCritic(NetworkConfig()))
    out = tmp_path / "select.csv"
    args = [str(DEFAULT_MODEL), str(untrained), "--map", "empty", "--obstacles", "5", "--speed", "0.1",
            "--episodes", "1", "--seed", "1", "--seed", "2", "--out", str(out), "--no-progress"]
    assert main(args) == 0
    table = capsys.readouterr().out.strip().splitlines()
    rows = _rows(out)
    assert [(r["model"], r["seed"]) for r in rows] == [(str(DEFAULT_MODEL), "1"), (str(DEFAULT_MODEL), "2"),
                                                       (str(untrained), "1"), (str(untrained), "2")]
    trained = [r for r in rows if r["model"] == str(DEFAULT_MODEL)]
    assert all(r["success_pct"] == "100.0" and r["goals"] == "1" for r in trained)  # an easy cell
    assert all(r["success_pct"] == "0.0" for r in rows if r["model"] == str(untrained))
    assert table[0] == "| model | seed 1 [%] | seed 2 [%] | mean [%] | collisions | timeouts |"
    assert table[2].startswith(f"| {DEFAULT_MODEL} | 100.0 | 100.0 | 100.0 |") and str(untrained) in table[3]
    # Same command again: nothing runs again, the same ranking comes back from the CSV.
    assert main(args) == 0
    assert capsys.readouterr().out.strip().splitlines() == table and len(_rows(out)) == 4


def test_bad_model_files_and_foreign_csvs_are_one_line_errors(tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_text("not a model")
    assert main([str(bad), "--out", str(tmp_path / "s.csv"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.pt" in err and not (tmp_path / "s.csv").exists()
    foreign = tmp_path / "other.csv"
    foreign.write_text("a,b\n1,2\n")
    assert main([str(DEFAULT_MODEL), "--out", str(foreign), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a selection CSV" in err and ",".join(COLUMNS) not in foreign.read_text()
    assert main([str(DEFAULT_MODEL), "--episodes", "0", "--out", str(tmp_path / "x.csv")]) == 2
