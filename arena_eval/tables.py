"""Markdown tables of summary.csv: the paper's layout (Table "Quantitative evaluations") and a long one.

    python -m arena_eval.tables DIR [--long]
    python -m arena_eval.tables DIR --compare OTHER_DIR   # e.g. spatial_horizon vs subsample
    python -m arena_eval.tables DIR [DIR ...] --paper     # Table I, ours beside the paper's (arena_eval.paper_table)

``paper_tables``: one table per map; rows are planners grouped by obstacle speed, columns
are Time [s], Path [m], Collisions, Success [%] for each obstacle count, as in the paper.
``long_table``: one row per cell with every column (episodes and mean replans too).
``compare_table``: two runs of the same grid side by side (success, time, collisions,
replans per cell, plus an overall row), e.g. two waypoint modes on the same seeds.
Time and Path are means over successful episodes ("-" when none succeeded); Collisions
is the total over the cell's episodes.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any, Iterable, Mapping

from arena_eval import cli
from arena_eval.results import SUMMARY_CSV, merged_summaries, read_summary
from arena_sim.errors import ArenaError


def _get(s: Any, key: str) -> Any:
    return s[key] if isinstance(s, Mapping) else getattr(s, key)


def _num(x: float, nd: int) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


def _speed(v: float) -> str:
    return f"{v:g}"


def markdown_table(header: list[str], rows: list[list[str]], align: list[str] | None = None) -> str:
    align = align or ["---:"] * len(header)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def long_table(summaries: Iterable[Any]) -> str:
    """One row per cell: planner, map, obstacles, v_obs, episodes, Time, Path, Collisions, Success, replans."""
    header = ["Planner", "Map", "Obstacles", "v_obs [m/s]", "Episodes", "Time [s]", "Path [m]", "Collisions",
              "Success [%]", "Replans / ep."]
    rows = [[str(_get(s, "planner")), str(_get(s, "map")), str(_get(s, "obstacles")), _speed(_get(s, "speed")),
             str(_get(s, "episodes")), _num(_get(s, "time_s"), 1), _num(_get(s, "path_m"), 2),
             str(_get(s, "collisions")), _num(_get(s, "success_pct"), 1), _num(_get(s, "replans_mean"), 2)]
            for s in summaries]
    return markdown_table(header, rows, [":---", ":---"] + ["---:"] * (len(header) - 2))


def paper_tables(summaries: Iterable[Any]) -> str:
    """One markdown table per map in the paper's layout; cells missing from the run show "-"."""
    summaries = list(summaries)
    out = []
    maps = list(dict.fromkeys(_get(s, "map") for s in summaries))
    for map_ in maps:
        cells = [s for s in summaries if _get(s, "map") == map_]
        obstacles = sorted({_get(s, "obstacles") for s in cells})
        speeds = sorted({_get(s, "speed") for s in cells})
        planners = list(dict.fromkeys(_get(s, "planner") for s in cells))
        by_key = {(_get(s, "planner"), _get(s, "obstacles"), _get(s, "speed")): s for s in cells}
        header = ["v_obs", "Planner"]
        for n in obstacles:
            header += [f"{n} obst.: Time [s]", "Path [m]", "Coll.", "Succ. [%]"]
        rows = []
        for v in speeds:
            for i, planner in enumerate(planners):
                row = [f"{_speed(v)} m/s" if i == 0 else "", planner]
                for n in obstacles:
                    s = by_key.get((planner, n, v))
                    if s is None:
                        row += ["-"] * 4
                    else:
                        row += [_num(_get(s, "time_s"), 1), _num(_get(s, "path_m"), 2), str(_get(s, "collisions")),
                                _num(_get(s, "success_pct"), 1)]
                rows.append(row)
        episodes = sorted({_get(s, "episodes") for s in cells})
        eps = "/".join(map(str, episodes))
        out.append(f"**{map_}** ({eps} episodes per cell)\n\n"
                   + markdown_table(header, rows, [":---", ":---"] + ["---:"] * (len(header) - 2)))
    return "\n\n".join(out)


def totals(cells: list) -> dict:
    """Totals over cells: success and replans weighted by episodes, time by successes."""
    eps = sum(_get(s, "episodes") for s in cells)
    wins = [(_get(s, "episodes") * _get(s, "success_pct") / 100, _get(s, "time_s")) for s in cells]
    n_win = sum(w for w, _ in wins)
    return {"episodes": eps, "success_pct": 100 * n_win / eps if eps else math.nan,
            "time_s": sum(w * t for w, t in wins if w > 0) / n_win if n_win else math.nan,
            "collisions": sum(_get(s, "collisions") for s in cells),
            "replans_mean": sum(_get(s, "episodes") * _get(s, "replans_mean") for s in cells) / eps if eps else math.nan}


def compare_table(a: Iterable[Any], b: Iterable[Any], label_a: str = "A", label_b: str = "B") -> str:
    """Cells present in both runs (matched by planner, map, obstacles, speed), side by side."""
    def key(s):
        return (_get(s, "planner"), _get(s, "map"), _get(s, "obstacles"), _get(s, "speed"))
    b_by = {key(s): s for s in b}
    pairs = [(s, b_by[key(s)]) for s in a if key(s) in b_by]
    header = ["Planner", "Map", "Obst.", "v_obs"]
    for lab in (label_a, label_b):
        header += [f"{lab}: Succ. [%]", "Time [s]", "Coll.", "Replans"]

    def cols(s):
        return [_num(_get(s, "success_pct"), 1), _num(_get(s, "time_s"), 1), str(_get(s, "collisions")),
                _num(_get(s, "replans_mean"), 2)]
    rows = [[str(x) if i < 3 else _speed(x) for i, x in enumerate(key(sa))] + cols(sa) + cols(sb) for sa, sb in pairs]
    if pairs:
        rows.append(["**all**", "", "", ""] + cols(totals([p[0] for p in pairs])) + cols(totals([p[1] for p in pairs])))
    return markdown_table(header, rows, [":---", ":---"] + ["---:"] * (len(header) - 2))


def overall_table(summaries: Iterable[Any]) -> str:
    """One row per planner: totals over all its cells, and its success on each map."""
    summaries = list(summaries)
    maps = list(dict.fromkeys(_get(s, "map") for s in summaries))
    planners = list(dict.fromkeys(_get(s, "planner") for s in summaries))
    header = ["Planner", "Episodes", "Succ. [%]", "Time [s]", "Coll.", "Replans"] + [f"{m}: Succ. [%]" for m in maps]
    rows = []
    for planner in planners:
        cells = [s for s in summaries if _get(s, "planner") == planner]
        o = totals(cells)
        per_map = [totals([s for s in cells if _get(s, "map") == m]) for m in maps]
        rows.append([planner, str(o["episodes"]), _num(o["success_pct"], 1), _num(o["time_s"], 1), str(o["collisions"]),
                     _num(o["replans_mean"], 2)] + [_num(pm["success_pct"], 1) for pm in per_map])
    return markdown_table(header, rows, [":---"] + ["---:"] * (len(header) - 1))


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m arena_eval.tables", description="Markdown tables of a results directory.")
    p.add_argument("path", type=Path, nargs="+", help="results directory (or its summary.csv); several are merged")
    p.add_argument("--long", action="store_true", help="one row per cell instead of the paper's layout")
    p.add_argument("--compare", type=Path, help="a second results directory to set side by side (same planners)")
    p.add_argument("--overall", action="store_true", help="one row per planner: totals over its cells, success per map")
    p.add_argument("--paper", action="store_true",
                   help="Table I as the paper has it (two-map means, Overall/Empty/Office), ours (paper) in each entry, "
                        "and each planner's success with a 95 %% interval")
    p.add_argument("--readme", type=Path, metavar="FILE",
                   help="with --paper: write Table I, the intervals and their reading into FILE between its "
                        "'<!-- table1:begin -->' and '<!-- table1:end -->' lines instead of printing them")
    args = p.parse_args(argv)
    if args.readme is not None and not args.paper:
        return cli.fail("--readme writes the --paper tables: give --paper too")

    def load(path: Path):
        return read_summary(path / SUMMARY_CSV if path.is_dir() else path)
    try:
        summaries = merged_summaries([load(path) for path in args.path], args.path)
        other = load(args.compare) if args.compare is not None else None
    except ArenaError as e:
        return cli.fail(str(e))
    if other is not None:
        print(compare_table(summaries, other, "+".join(path.name for path in args.path), args.compare.name))
    elif args.paper and args.readme is not None:
        from arena_eval.paper_reading import readme_block, rewrite_readme
        try:
            rewrite_readme(args.readme, readme_block(summaries))
        except ArenaError as e:
            return cli.fail(str(e))
        print(f"Table I and its reading written into {args.readme}")
    elif args.paper:
        from arena_eval.paper_table import success_intervals, table_one
        print(table_one(summaries) + "\n\n" + success_intervals(summaries))
    elif args.overall:
        print(overall_table(summaries))
    else:
        print(long_table(summaries) if args.long else paper_tables(summaries))
    return 0


if __name__ == "__main__":
    sys.exit(main())
