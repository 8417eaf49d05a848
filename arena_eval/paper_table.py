"""Table I of the paper, ours beside the paper's (``python -m arena_eval.tables DIR ... --paper``).

The paper's nine upper cells (obstacle speed x obstacle count) are means over its two maps
(office and empty), 100 runs per map; its lower block gives Overall (the mean of the nine
cells), Empty and Office (means of each map's nine cells). Ours is computed the same way from
summary.csv rows: a cell's Success, Time and Path are the two maps' means, its Collisions the
mean of the two maps' totals scaled to the paper's 100 runs per map (a run of 20 episodes with
3 collisions counts 15), so that the counts compare. A cell with one map only, or with no success on a map (no Time,
no Path), shows what it has and is marked ``*``. Each entry reads ``ours (paper)``.

Beside Table I, ``success_intervals`` gives each planner's overall success over all its
episodes with a 95 % Wilson interval, so that two planners' numbers can be told apart from noise.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Iterable

from arena_eval.tables import markdown_table

PAPER_CSV = Path(__file__).resolve().parent / "data" / "paper_table1.csv"
# Our registry names -> the paper's.
PAPER_NAMES = {"drl": "ARENA", "cadrl": "CADRL", "dwa": "DWA", "mpc": "MPC", "teb": "TEB"}
METRICS = (("time_s", "Time [s]", 1), ("path_m", "Path [m]", 2), ("collisions", "Coll.", 1),
           ("success_pct", "Succ. [%]", 1))


def read_paper(path: Path = PAPER_CSV) -> dict[tuple, dict]:
    """{(block, PAPER_NAME, v_obs or None, obstacles or None): {metric: float}}."""
    with open(path, encoding="utf-8") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    out = {}
    for r in rows:
        key = (r["block"], r["planner"], float(r["v_obs"]) if r["v_obs"] else None,
               int(r["obstacles"]) if r["obstacles"] else None)
        out[key] = {m: float(r[m]) for m, _, _ in METRICS}
    return out


def _mean(values: list[float]) -> float:
    vals = [v for v in values if not math.isnan(v)]
    return sum(vals) / len(vals) if vals else math.nan


def _value(row: dict, metric: str) -> float:
    """A summary row's metric; collisions per 100 episodes, the paper's runs per map and cell."""
    if metric == "collisions":
        return 100.0 * float(row["collisions"]) / int(row["episodes"])
    if metric == "success_pct":  # from the count: summary.csv rounds to 0.1, and means of rounded values drift
        return 100.0 * successes(row) / int(row["episodes"])
    return float(row[metric])


def successes(row: dict) -> int:
    """A summary row's successful episodes, recovered from its rounded Success [%]."""
    return round(float(row["success_pct"]) * int(row["episodes"]) / 100.0)


def two_map_cells(summaries: Iterable[dict]) -> dict[tuple, dict]:
    """{(planner, v_obs, obstacles): {metric: mean over maps, "maps": n, "complete": bool}}."""
    by: dict[tuple, list[dict]] = {}
    for s in summaries:
        by.setdefault((s["planner"], float(s["speed"]), int(s["obstacles"])), []).append(s)
    out = {}
    for key, rows in by.items():
        cell = {m: _mean([_value(r, m) for r in rows]) for m, _, _ in METRICS}
        cell["maps"] = len({r["map"] for r in rows})
        cell["complete"] = cell["maps"] == 2 and all(not math.isnan(float(r["time_s"])) for r in rows)
        cell["episodes"] = sum(int(r["episodes"]) for r in rows)
        out[key] = cell
    return out


def block_means(summaries: list[dict], planner: str) -> dict[str, dict]:
    """Overall (mean of the two-map cells) and per-map means of the cells, for one planner."""
    rows = [s for s in summaries if s["planner"] == planner]
    cells = [c for (p, _, _), c in two_map_cells(rows).items()]
    out = {"overall": {m: _mean([c[m] for c in cells]) for m, _, _ in METRICS}}
    for map_ in ("empty", "office"):
        mrows = [s for s in rows if s["map"] == map_]
        if mrows:
            out[map_] = {m: _mean([_value(s, m) for s in mrows]) for m, _, _ in METRICS}
    return out


def _fmt(x: float, nd: int) -> str:
    return "-" if x is None or math.isnan(x) else f"{x:.{nd}f}"


def _pair(ours: dict | None, paper: dict | None, metric: str, nd: int, mark: str = "") -> str:
    a = _fmt(ours[metric], nd) + mark if ours is not None else "-"
    b = _fmt(paper[metric], nd) if paper is not None else "-"
    return f"{a} ({b})"


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate, in percent."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return 100 * (c - h), 100 * (c + h)


def difference(a: tuple[int, int], b: tuple[int, int], z: float = 1.96) -> tuple[float, float, float]:
    """Success rate a minus b in points, with a 95 % interval (Newcombe's hybrid of the two Wilson
    intervals): a gap whose interval holds 0 is no gap."""
    (ka, na), (kb, nb) = a, b
    if not na or not nb:
        return math.nan, math.nan, math.nan
    pa, pb = ka / na, kb / nb
    la, ua = (x / 100 for x in wilson(ka, na, z))
    lb, ub = (x / 100 for x in wilson(kb, nb, z))
    d = pa - pb
    lo = d - math.sqrt((pa - la) ** 2 + (ub - pb) ** 2)
    hi = d + math.sqrt((ua - pa) ** 2 + (pb - lb) ** 2)
    return 100 * d, 100 * lo, 100 * hi


def table_one(summaries: Iterable[dict], paper: dict[tuple, dict] | None = None) -> str:
    """Markdown: the nine two-map cells per planner, then Overall, Empty and Office."""
    summaries = list(summaries)
    paper = read_paper() if paper is None else paper
    planners = list(dict.fromkeys(s["planner"] for s in summaries))
    cells = two_map_cells(summaries)
    speeds = sorted({k[1] for k in cells})
    counts = sorted({k[2] for k in cells})
    header = ["v_obs", "Planner"]
    for n in counts:
        header += [f"{n} obst.: {label}" if i == 0 else label for i, (_, label, _) in enumerate(METRICS)]
    rows = []
    for v in speeds:
        for i, planner in enumerate(planners):
            row = [f"{v:g} m/s" if i == 0 else "", planner]
            for n in counts:
                c = cells.get((planner, v, n))
                ref = paper.get(("cell", PAPER_NAMES.get(planner, planner), v, n))
                mark = "" if c is None or c["complete"] else "*"
                row += [_pair(c, ref, m, nd, mark) for m, _, nd in METRICS]
            rows.append(row)
    lower_header = ["Block", "Planner"] + [label for _, label, _ in METRICS]
    lower = []
    for block in ("overall", "empty", "office"):
        for i, planner in enumerate(planners):
            ours = block_means(summaries, planner).get(block)
            ref = paper.get((block, PAPER_NAMES.get(planner, planner), None, None))
            lower.append([block.capitalize() if i == 0 else "", planner] + [_pair(ours, ref, m, nd) for m, _, nd in METRICS])

    def md(h, rs):
        return markdown_table(h, rs, [":---", ":---"] + ["---:"] * (len(h) - 2))
    episodes = sorted({int(s["episodes"]) for s in summaries})
    note = (f"Each entry: ours (paper). Upper block: means over the two maps, {'/'.join(map(str, episodes))} "
            "episodes per map and cell here (the paper: 100); Coll.: collisions per 100 episodes; "
            "`*`: one map only, or a map without a success.")
    return "\n\n".join([md(header, rows), md(lower_header, lower), note])


def success_intervals(summaries: Iterable[dict]) -> str:
    """Markdown: each planner's success over all episodes (and per map), with 95 % Wilson intervals."""
    summaries = list(summaries)
    header = ["Planner", "Episodes", "Succ. [%]", "95 % interval", "office: Succ. [%] (95 %)", "empty: Succ. [%] (95 %)"]
    planners = list(dict.fromkeys(s["planner"] for s in summaries))
    reference = "drl" if "drl" in planners else None
    if reference:
        header.append("drl minus this [points] (95 %)")

    def rate(rows_: list[dict]) -> tuple[int, int]:
        n = sum(int(r["episodes"]) for r in rows_)
        k = sum(successes(r) for r in rows_)
        return k, n
    ref_rate = rate([s for s in summaries if s["planner"] == reference]) if reference else None
    rows = []
    for planner in planners:
        mine = [s for s in summaries if s["planner"] == planner]
        k, n = rate(mine)
        lo, hi = wilson(k, n)
        per_map = []
        for map_ in ("office", "empty"):
            km, nm = rate([s for s in mine if s["map"] == map_])
            a, b = wilson(km, nm)
            per_map.append(f"{_fmt(100 * km / nm if nm else math.nan, 1)} ({_fmt(a, 1)}-{_fmt(b, 1)})")
        row = [planner, str(n), _fmt(100 * k / n if n else math.nan, 1), f"{_fmt(lo, 1)}-{_fmt(hi, 1)}"] + per_map
        if reference:
            d, a, b = difference(ref_rate, (k, n))
            row.append("-" if planner == reference else f"{_fmt(d, 1)} ({_fmt(a, 1)} to {_fmt(b, 1)})")
        rows.append(row)
    return markdown_table(header, rows, [":---"] + ["---:"] * (len(header) - 1))
