"""The generated reading of Table I: verdicts follow the intervals, and README's block is rewritten."""
import subprocess
import sys

import pytest

from arena_eval.paper_reading import BEGIN, END, reading, readme_block, rewrite_readme
from arena_eval.results import SUMMARY_COLUMNS
from arena_sim.errors import ArenaError

CELLS = [(n, v) for n in (5, 10, 20) for v in (0.1, 0.2, 0.3)]


def grid(planner, success, episodes=100, collisions=10, hard=None):
    """Rows for both maps and all nine cells at one success rate (``hard``: the 20 / 0.3 cell's)."""
    rows = []
    for map_ in ("office", "empty"):
        for n, v in CELLS:
            pct = hard if hard is not None and (n, v) == (20, 0.3) else success
            rows.append({"planner": planner, "map": map_, "obstacles": n, "speed": v, "episodes": episodes,
                         "success_pct": pct, "time_s": 100.0, "path_m": 28.0, "collisions": collisions,
                         "replans_mean": 0.0})
    return rows


def bullet(lines, head):
    return next(b for b in lines if b.startswith(f"**{head}"))


def test_a_gap_inside_the_noise_is_called_so_and_a_real_one_is_not():
    close = reading(grid("drl", 95.0) + grid("mpc", 94.0))
    assert "mpc 1.0 points" in bullet(close, "ARENA minus") and "inside the noise" in bullet(close, "ARENA minus")
    far = reading(grid("drl", 95.0) + grid("dwa", 70.0))
    assert "dwa 25.0 points" in bullet(far, "ARENA minus") and "noise" not in bullet(far, "ARENA minus")


def test_the_paper_figure_is_beaten_matched_or_missed_by_the_interval():
    # The paper's ARENA overall: 94.61 %. 1800 episodes at 99 % clear it; at 94 % hold it; at 80 % miss it.
    assert "beaten" in bullet(reading(grid("drl", 99.0)), "ARENA's overall")
    assert "matched, not beaten" in bullet(reading(grid("drl", 94.0)), "ARENA's overall")
    assert "below it" in bullet(reading(grid("drl", 80.0)), "ARENA's overall")


def test_the_hard_cell_target_and_the_counts_are_read_from_the_rows():
    met = bullet(reading(grid("drl", 90.0, hard=97.0)), "The target")
    assert "97.0 % (194 of 200" in met and met.endswith(": met.")
    open_ = bullet(reading(grid("drl", 90.0, hard=81.0)), "The target")
    assert "neither met nor missed" in open_
    assert bullet(reading(grid("drl", 90.0, hard=60.0)), "The target").endswith(": missed.")
    coll = bullet(reading(grid("drl", 90.0, collisions=5) + grid("teb", 60.0, collisions=50)), "Collisions")
    assert "teb 50.0" in coll and "drl 5.0" in coll


def test_without_the_reference_planner_it_says_so():
    with pytest.raises(ArenaError, match="'drl'"):
        reading(grid("mpc", 90.0))


def test_readme_block_is_written_between_the_markers_only(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# Title\nbefore\n{BEGIN}\nold table\n{END}\nafter\n")
    rewrite_readme(readme, readme_block(grid("drl", 95.0) + grid("mpc", 90.0)))
    text = readme.read_text()
    assert text.startswith("# Title\nbefore\n") and text.endswith(f"{END}\nafter\n")
    assert "old table" not in text and "| Overall | drl |" in text and "|  | mpc |" in text and "Episodes per map and cell: 100" in text
    rewrite_readme(readme, "second")  # a rerun replaces the block again
    assert f"{BEGIN}\nsecond\n{END}" in readme.read_text()


@pytest.mark.parametrize("body", ["no markers at all\n", f"{BEGIN}\n{END}\n{BEGIN}\n{END}\n"])
def test_a_readme_without_exactly_one_marker_pair_is_a_one_line_error(tmp_path, body):
    readme = tmp_path / "README.md"
    readme.write_text(body)
    out = tmp_path / "run"
    out.mkdir()
    rows = grid("drl", 95.0)
    (out / "summary.csv").write_text("\n".join([",".join(SUMMARY_COLUMNS)]
                                               + [",".join(str(r[k]) for k in SUMMARY_COLUMNS) for r in rows]) + "\n")
    r = subprocess.run([sys.executable, "-m", "arena_eval.tables", str(out), "--paper", "--readme", str(readme)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "exactly one" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert readme.read_text() == body
    r = subprocess.run([sys.executable, "-m", "arena_eval.tables", str(out), "--readme", str(readme)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--paper" in r.stderr


def test_cadrl_is_read_per_speed_against_the_papers_cadrl():
    rows = grid("cadrl", 95.0)
    for r in rows:
        r["success_pct"] = {0.1: 95.0, 0.2: 90.0, 0.3: 60.0}[r["speed"]]
    text = bullet(reading(grid("drl", 95.0) + rows), "CADRL per obstacle speed")
    # The paper's CADRL at 0.3 m/s: 86.5, 75, 62 over 5/10/20 obstacles, mean 74.5.
    assert "0.3 m/s 60.0 % (paper 74.5, -14.5)" in text and "lower at the fastest obstacles, as in the paper" in text
    flat = bullet(reading(grid("drl", 95.0) + grid("cadrl", 90.0)), "CADRL per obstacle speed")
    assert "no change from the slowest to the fastest obstacles beyond the noise, unlike the paper" in flat
