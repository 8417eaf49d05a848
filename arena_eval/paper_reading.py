"""What Table I says, in sentences with their intervals (``python -m arena_eval.tables ... --paper
--readme README.md`` writes them into README between its ``table1`` markers).

Every claim is a success rate over episodes with a 95 % Wilson interval, or a gap between two
rates with Newcombe's interval; a gap whose interval holds 0 is called "inside the noise", and a
target is "met" only when the whole interval clears it. Nothing here is typed by hand: rerun
it when the grid grows.
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Iterable

from arena_eval.paper_table import (PAPER_NAMES, successes, difference, read_paper, success_intervals, table_one,
                                    wilson)
from arena_sim.errors import ArenaError

REFERENCE = "drl"
BEGIN, END = "<!-- table1:begin -->", "<!-- table1:end -->"
# The target for the hardest cell: at least this success at 20 obstacles and 0.3 m/s.
HARD_CELL, HARD_TARGET = (0.3, 20), 81.0


def _rate(rows: Iterable[dict]) -> tuple[int, int]:
    rows = list(rows)
    return sum(successes(r) for r in rows), sum(int(r["episodes"]) for r in rows)


def _pct(k: int, n: int) -> str:
    return f"{100 * k / n:.1f}" if n else "-"


def _gap(a: tuple[int, int], b: tuple[int, int]) -> tuple[str, bool]:
    """'5.0 points (2.8 to 7.3)' and whether the interval excludes 0."""
    d, lo, hi = difference(a, b)
    return f"{d:.1f} points ({lo:.1f} to {hi:.1f})", not (lo <= 0.0 <= hi)


def _against_best(of: dict[str, list[dict]], others: list[str], keep) -> tuple | None:
    """(ARENA's rate, the best other planner, its rate) over the summary rows ``keep`` selects;
    None when ARENA or every other planner has no episode there."""
    mine = _rate(s for s in of[REFERENCE] if keep(s))
    rates = {p: _rate(s for s in of[p] if keep(s)) for p in others}
    rated = {p: r for p, r in rates.items() if r[1]}
    if not mine[1] or not rated:
        return None
    best = max(rated, key=lambda p: rated[p][0] / rated[p][1])
    return mine, best, rated[best]


def _against_target(k: int, n: int, target: float) -> str:
    lo, hi = wilson(k, n)
    verdict = "met" if lo >= target else "missed" if hi < target else "neither met nor missed"
    return f"{_pct(k, n)} % ({k} of {n}, interval {lo:.1f}-{hi:.1f}) against at least {target:g} %: {verdict}"


def reading(summaries: Iterable[dict], paper: dict | None = None) -> list[str]:
    """Markdown bullets: the reference planner's overall success against the paper's, its gap to each
    other planner, collisions, the 0.3 m/s cells, the hardest cell's target and each map."""
    summaries = list(summaries)
    paper = read_paper() if paper is None else paper
    planners = list(dict.fromkeys(s["planner"] for s in summaries))
    if REFERENCE not in planners:
        raise ArenaError(f"the reading compares with {REFERENCE!r}, which has no rows here")
    others = [p for p in planners if p != REFERENCE]
    of = {p: [s for s in summaries if s["planner"] == p] for p in planners}
    ref = _rate(of[REFERENCE])
    out = []

    lo, hi = wilson(*ref)
    target = paper.get(("overall", PAPER_NAMES[REFERENCE], None, None), {}).get("success_pct", math.nan)
    verdict = ("beaten" if lo > target else "below it" if hi < target else
               "matched, not beaten (the paper's figure lies inside the interval)")
    out.append(f"**ARENA's overall success:** {_pct(*ref)} % (95 % interval {lo:.1f}-{hi:.1f} %, {ref[1]} "
               f"episodes), against the paper's {target:g} %: {verdict}.")

    gaps = []
    for p in others:
        text, real = _gap(ref, _rate(of[p]))
        gaps.append(f"{p} {text}" + ("" if real else ", inside the noise"))
    out.append("**ARENA minus each other planner** (success, all episodes): " + "; ".join(gaps) + ".")

    def per100(rows):
        n = sum(int(r["episodes"]) for r in rows)
        return 100 * sum(int(r["collisions"]) for r in rows) / n if n else math.nan
    out.append("**Collisions per 100 episodes:** " + ", ".join(f"{p} {per100(of[p]):.1f}" for p in planners) + ".")

    fastest = max(float(s["speed"]) for s in summaries)
    lines = []
    for n_obs in sorted({int(s["obstacles"]) for s in summaries}):
        match = _against_best(of, others, lambda s: float(s["speed"]) == fastest and int(s["obstacles"]) == n_obs)
        if match is None:
            continue
        mine, best, theirs = match
        text, real = _gap(mine, theirs)
        lines.append(f"  - {n_obs} obstacles ({mine[1]} episodes): ARENA {_pct(*mine)} %, the best other {best} "
                     f"{_pct(*theirs)} %, a gap of {text}" + ("" if real else ", inside the noise") + ".")
    if lines:
        out.append(f"**The {fastest:g} m/s cells** (both maps), ARENA against the best other planner of each:\n"
                   + "\n".join(lines))

    v, n_obs = HARD_CELL
    hard = _rate(s for s in of[REFERENCE] if float(s["speed"]) == v and int(s["obstacles"]) == n_obs)
    if hard[1]:
        out.append(f"**The target at {n_obs} obstacles and {v:g} m/s:** ARENA "
                   + _against_target(*hard, HARD_TARGET) + ".")

    per_map = []
    for p in planners:
        parts = []
        for map_ in ("office", "empty"):
            k, n = _rate(s for s in of[p] if s["map"] == map_)
            ref_map = paper.get((map_, PAPER_NAMES.get(p, p), None, None), {}).get("success_pct")
            if n:
                parts.append(f"{map_} {_pct(k, n)}" + (f" ({ref_map:g})" if ref_map is not None else ""))
        per_map.append(f"  - {p}: " + ", ".join(parts) + ".")
    out.append("**Success per map, ours (paper):**\n" + "\n".join(per_map))

    maps = []
    for map_ in ("office", "empty"):
        match = _against_best(of, others, lambda s: s["map"] == map_)
        if match is None:
            continue
        mine, best, theirs = match
        text, real = _gap(mine, theirs)
        maps.append(f"{map_}: ARENA minus {best} (the best other there) {text}" + ("" if real else ", inside the noise"))
    if maps:
        out.append("**Per map:** " + "; ".join(maps) + ".")
    if "cadrl" in planners:
        out.append(_one_speed_reading(of["cadrl"], paper))
    return out


def _one_speed_reading(rows: list[dict], paper: dict) -> str:
    """CADRL per obstacle speed against the paper's CADRL (trained at one speed, 0.2 m/s), and
    whether its success falls from the slowest to the fastest obstacles, as the paper found."""
    speeds = sorted({float(r["speed"]) for r in rows})
    parts = []
    for v in speeds:
        k, n = _rate(r for r in rows if float(r["speed"]) == v)
        cells = [val["success_pct"] for (b, name, pv, _), val in paper.items()
                 if b == "cell" and name == "CADRL" and pv == v]
        ref = sum(cells) / len(cells) if cells else math.nan
        parts.append(f"{v:g} m/s {_pct(k, n)} % (paper {ref:.1f}, {100 * k / n - ref:+.1f})")
    slow = _rate(r for r in rows if float(r["speed"]) == speeds[0])
    fast = _rate(r for r in rows if float(r["speed"]) == speeds[-1])
    text, real = _gap(fast, slow)
    trend = ("lower at the fastest obstacles, as in the paper" if real and fast[0] / fast[1] < slow[0] / slow[1]
             else "higher at the fastest obstacles, unlike the paper" if real else
             "no change from the slowest to the fastest obstacles beyond the noise, unlike the paper")
    return ("**CADRL per obstacle speed** (trained at 0.2 m/s; means over its cells, ours against the paper's): "
            + "; ".join(parts) + f". {speeds[-1]:g} minus {speeds[0]:g} m/s: {text}, {trend}.")


def readme_block(summaries: Iterable[dict]) -> str:
    """Table I, the intervals and the reading, as README holds them between its markers."""
    summaries = list(summaries)
    tables = table_one(summaries).rsplit("\n\n", 1)[0]  # README explains the entries in its own words
    episodes = sorted({int(s["episodes"]) for s in summaries})
    planners = list(dict.fromkeys(s["planner"] for s in summaries))
    count = {p: sum(int(s["episodes"]) for s in summaries if s["planner"] == p) for p in planners}
    head = (f"Episodes per map and cell: {'/'.join(map(str, episodes))} (the paper: 100); per planner: "
            + ", ".join(f"{p} {n}" for p, n in count.items()) + ".")
    bullets = "\n".join(f"- {b}" for b in reading(summaries))
    return "\n\n".join([head, tables, success_intervals(summaries), "Reading it (generated from the CSVs):\n" + bullets])


def rewrite_readme(path: Path, block: str) -> None:
    """Replace what lies between the ``table1`` markers of ``path`` with ``block``."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ArenaError(f"{path}: cannot read it ({e.strerror or e})") from None
    pattern = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    if len(pattern.findall(text)) != 1:
        raise ArenaError(f"{path}: needs exactly one {BEGIN} ... {END} pair to write Table I into")
    path.write_text(pattern.sub(lambda _: f"{BEGIN}\n{block}\n{END}", text), encoding="utf-8")
