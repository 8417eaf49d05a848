"""Markdown tables of summary.csv: the paper's layout (Table "Quantitative evaluations") and a long one.

    python -m arena_eval.tables DIR [--long]

``paper_tables``: one table per map; rows are planners grouped by obstacle speed, columns
are Time [s], Path [m], Collisions, Success [%] for each obstacle count, as in the paper.
``long_table``: one row per cell with every column (episodes and mean replans too).
Time and Path are means over successful episodes ("-" when none succeeded); Collisions
is the total over the cell's episodes.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any, Iterable, Mapping

from arena_eval import cli
from arena_eval.results import SUMMARY_CSV, read_summary
from arena_sim.errors import ArenaError


def _get(s: Any, key: str) -> Any:
    return s[key] if isinstance(s, Mapping) else getattr(s, key)


def _num(x: float, nd: int) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


def _speed(v: float) -> str:
    return f"{v:g}"


def _markdown(header: list[str], rows: list[list[str]], align: list[str] | None = None) -> str:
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
    return _markdown(header, rows, [":---", ":---"] + ["---:"] * (len(header) - 2))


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
                   + _markdown(header, rows, [":---", ":---"] + ["---:"] * (len(header) - 2)))
    return "\n\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m arena_eval.tables", description="Markdown tables of a results directory.")
    p.add_argument("path", type=Path, help="results directory (or its summary.csv)")
    p.add_argument("--long", action="store_true", help="one row per cell instead of the paper's layout")
    args = p.parse_args(argv)
    path = args.path / SUMMARY_CSV if args.path.is_dir() else args.path
    try:
        summaries = read_summary(path)
    except ArenaError as e:
        return cli.fail(str(e))
    print(long_table(summaries) if args.long else paper_tables(summaries))
    return 0


if __name__ == "__main__":
    sys.exit(main())
