"""Table I in the paper's layout: two-map means, Overall/Empty/Office, ours beside the paper's."""
import math
import subprocess
import sys

import pytest

from arena_eval.paper_table import block_means, read_paper, success_intervals, table_one, two_map_cells, wilson
from arena_eval.results import SUMMARY_COLUMNS


def row(planner, map_, n, v, success, time_s=100.0, path_m=28.0, collisions=4, episodes=100):
    return {"planner": planner, "map": map_, "obstacles": n, "speed": v, "episodes": episodes,
            "success_pct": success, "time_s": time_s, "path_m": path_m, "collisions": collisions, "replans_mean": 1.0}


def test_the_paper_data_holds_its_own_check():
    paper = read_paper()
    for name in ("ARENA", "CADRL", "DWA", "MPC", "TEB"):
        cells = [v["success_pct"] for (b, p, _, _), v in paper.items() if b == "cell" and p == name]
        assert len(cells) == 9
        # The paper's Overall success is the mean of its nine cells (to its rounding; TEB's
        # printed 91.83 is 0.16 off its cells' 91.67, the paper's own inconsistency).
        assert sum(cells) / 9 == pytest.approx(paper[("overall", name, None, None)]["success_pct"], abs=0.2)
    assert paper[("cell", "ARENA", 0.2, 10)]["success_pct"] == 94


def test_cells_are_means_of_the_two_maps_and_blocks_means_of_cells():
    rows = [row("drl", "office", 5, 0.1, 100.0, 90.0, 27.0, 2), row("drl", "empty", 5, 0.1, 90.0, 80.0, 29.0, 6),
            row("drl", "office", 10, 0.1, 80.0, 110.0, 30.0, 10), row("drl", "empty", 10, 0.1, 60.0, 100.0, 32.0, 20)]
    cells = two_map_cells(rows)
    c = cells[("drl", 0.1, 5)]
    assert (c["success_pct"], c["time_s"], c["path_m"], c["collisions"]) == (95.0, 85.0, 28.0, 4.0)
    assert c["complete"] and c["maps"] == 2
    blocks = block_means(rows, "drl")
    assert blocks["overall"]["success_pct"] == pytest.approx((95.0 + 70.0) / 2)
    assert blocks["office"]["success_pct"] == 90.0 and blocks["empty"]["success_pct"] == 75.0
    text = table_one(rows)
    assert "95.0 (100.0)" in text  # ours (the paper's ARENA at 0.1 m/s, 5 obstacles)
    assert "| Overall | drl |" in text and "| Office | drl |" in text


def test_a_cell_without_a_success_on_one_map_is_marked():
    rows = [row("dwa", "office", 20, 0.3, 0.0, math.nan, math.nan, 90), row("dwa", "empty", 20, 0.3, 50.0)]
    assert not two_map_cells(rows)[("dwa", 0.3, 20)]["complete"]
    assert "25.0*" in table_one(rows)


def test_wilson_interval():
    lo, hi = wilson(50, 100)
    assert lo == pytest.approx(40.4, abs=0.1) and hi == pytest.approx(59.6, abs=0.1)
    assert wilson(100, 100)[1] == pytest.approx(100.0) and wilson(100, 100)[0] == pytest.approx(96.3, abs=0.1)
    assert all(math.isnan(x) for x in wilson(0, 0))
    text = success_intervals([row("mpc", "office", 5, 0.1, 50.0), row("mpc", "empty", 5, 0.1, 100.0)])
    assert "| mpc | 200 | 75.0 |" in text and "50.0 (40.4-59.6)" in text


def test_cli_prints_table_one(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    lines = [",".join(SUMMARY_COLUMNS)]
    for r in (row("teb", "office", 5, 0.2, 90.0), row("teb", "empty", 5, 0.2, 100.0)):
        lines.append(",".join(str(r[k]) for k in SUMMARY_COLUMNS))
    (out / "summary.csv").write_text("\n".join(lines) + "\n")
    r = subprocess.run([sys.executable, "-m", "arena_eval.tables", str(out), "--paper"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "95.0 (98.0)" in r.stdout  # the paper's TEB at 0.2 m/s with 5 obstacles: 98 %
    assert "95 % interval" in r.stdout


def test_collisions_are_counted_per_100_episodes_as_the_paper_does():
    rows = [row("dwa", "office", 5, 0.1, 90.0, collisions=3, episodes=20),
            row("dwa", "empty", 5, 0.1, 100.0, collisions=1, episodes=10)]
    assert two_map_cells(rows)[("dwa", 0.1, 5)]["collisions"] == pytest.approx((15.0 + 10.0) / 2)
    assert block_means(rows, "dwa")["office"]["collisions"] == pytest.approx(15.0)


def test_difference_interval():
    from arena_eval.paper_table import difference
    d, lo, hi = difference((166, 180), (155, 180))  # 92.2 % against 86.1 %
    assert d == pytest.approx(6.1, abs=0.05) and lo < 0 < hi  # no gap at 180 episodes each
    d, lo, hi = difference((90, 100), (50, 100))
    assert d == pytest.approx(40.0) and 27 < lo < hi < 51
    text = success_intervals([row("drl", "office", 5, 0.1, 90.0), row("dwa", "office", 5, 0.1, 50.0)])
    assert "drl minus this" in text and "40.0 (" in text


def test_relative_performance_to_arena():
    from arena_eval.plots import relative
    rows = [row("drl", "office", 5, 0.3, 100.0, time_s=100.0, collisions=1),
            row("dwa", "office", 5, 0.3, 50.0, time_s=200.0, collisions=3)]
    assert relative(rows, "drl", "drl", "office", 0.3) == pytest.approx(100.0)
    # success 50/100, time 100/200, collisions (1+1)/(3+1): each half as good
    assert relative(rows, "dwa", "drl", "office", 0.3) == pytest.approx(50.0)
