"""The results directory: episodes.csv, summary.csv and one trajectory file per episode.

Layout of ``DIR``:
- ``episodes.csv``: one row per finished episode, columns ``EPISODE_COLUMNS``; appended and
  fsync'ed per episode, so an interrupted run keeps every finished episode.
- ``summary.csv``: the paper's columns per planner x map x obstacles x speed
  (``SUMMARY_COLUMNS``), rewritten at the end of a run.
- ``trajectories/<cell>_ep<k>.json``: the episode's trajectory ``[[t_s, x, y, theta], ...]``
  (t_s from the episode start), collision positions, start and goal, for plots.

``--resume`` reads the finished rows back (a truncated last line from a crash is cut off),
skips those episodes, and at the end rewrites episodes.csv in the plan's order, so the
final files equal those of an uninterrupted run (also with parallel jobs, which finish
episodes out of order). Both the headless runners and the ROS-mode evaluator use this.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

from arena_eval.metrics import CellSummary, EpisodeRecord, aggregate
from arena_sim.errors import ArenaError

EPISODE_COLUMNS = ("planner", "map", "obstacles", "speed", "seed", "episode", "reason", "success",
                   "time_s", "path_m", "collisions", "replans")
SUMMARY_COLUMNS = ("planner", "map", "obstacles", "speed", "episodes", "success_pct", "time_s", "path_m",
                   "collisions", "replans_mean")
EPISODES_CSV = "episodes.csv"
SUMMARY_CSV = "summary.csv"
TRAJECTORIES = "trajectories"


class ResultsError(ArenaError):
    """A results directory that cannot be written or resumed."""


@dataclass(frozen=True)
class CellKey:
    """One cell of a run: planner x map x obstacles x speed, with the suite seed."""

    planner: str
    map: str  # a shipped map's name or a map YAML path, as given
    obstacles: int
    speed: float  # obstacle speed, m/s
    seed: int  # suite seed

    @property
    def slug(self) -> str:
        """File-name-safe id, e.g. ``dwa_office_o10_v0.2_s1``."""
        m = self.map
        if "/" in m or m.endswith((".yaml", ".yml")):
            stem = Path(m).parent.name if Path(m).name == "map.yaml" else Path(m).stem
            m = f"{stem}-{hashlib.sha1(m.encode()).hexdigest()[:6]}"
        m = re.sub(r"[^A-Za-z0-9.-]+", "-", m)
        planner = re.sub(r"[^A-Za-z0-9.-]+", "-", self.planner)
        return f"{planner}_{m}_o{self.obstacles}_v{fmt_float(self.speed)}_s{self.seed}"


def fmt_float(x: float) -> str:
    """Shortest text that reads back to the same float (``0.2``, not ``0.20000000000000001``)."""
    return repr(float(x))


def episode_row(cell: CellKey, rec: EpisodeRecord) -> dict:
    """The episodes.csv row of one record, as text (time to 0.01 s, path to 1 mm)."""
    return {"planner": cell.planner, "map": cell.map, "obstacles": str(cell.obstacles),
            "speed": fmt_float(cell.speed), "seed": str(cell.seed), "episode": str(rec.episode),
            "reason": rec.reason, "success": "1" if rec.success else "0", "time_s": f"{rec.time_s:.2f}",
            "path_m": f"{rec.path_m:.3f}", "collisions": str(rec.collisions), "replans": str(rec.replans)}


def row_key(row: dict) -> tuple:
    """(planner, map, obstacles, speed, seed, episode) of a text row."""
    return (row["planner"], row["map"], int(row["obstacles"]), float(row["speed"]), int(row["seed"]),
            int(row["episode"]))


def parse_row(row: dict) -> dict:
    """Text row -> typed values (for aggregation and plots)."""
    return {"planner": row["planner"], "map": row["map"], "obstacles": int(row["obstacles"]),
            "speed": float(row["speed"]), "seed": int(row["seed"]), "episode": int(row["episode"]),
            "reason": row["reason"], "success": row["success"] == "1", "time_s": float(row["time_s"]),
            "path_m": float(row["path_m"]), "collisions": int(row["collisions"]), "replans": int(row["replans"])}


def _csv_line(values: Sequence[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(values)
    return buf.getvalue()


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _shown_header(line: str, limit: int = 80) -> str:
    """A bad first line for a one-line error: itself when short and printable, else what it is
    (a garbage or binary file would fill the terminal with bytes and escapes)."""
    if len(line) <= limit and line.isprintable():
        return f"the first line {line!r}"
    if line.isprintable():
        return f"the first line ({len(line)} characters, starting {line[:40]!r})"
    return f"the first line ({len(line)} characters, not text)"


def read_episodes(path: str | Path, repair: bool = False) -> list[dict]:
    """Rows of an episodes.csv as text dicts.

    A last line without its newline is what a crash leaves; it is dropped (and cut from
    the file when ``repair``). Any other bad line raises ``ResultsError`` naming the line.
    """
    path = Path(path)
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        cut = data.rfind(b"\n") + 1
        data = data[:cut]
        if repair:
            with open(path, "r+b") as f:
                f.truncate(cut)
                f.flush()
                os.fsync(f.fileno())
    text = data.decode("utf-8", errors="replace")
    if not text:
        return []
    first = text.split("\n", 1)[0].rstrip("\r")
    if first != ",".join(EPISODE_COLUMNS):  # checked before csv parses a file that may be no CSV at all
        raise ResultsError(f"{path}: {_shown_header(first)} is not the header "
                           f"{','.join(EPISODE_COLUMNS)!r} (not an episodes.csv of arena_eval)")
    try:
        lines = list(csv.reader(io.StringIO(text)))
    except csv.Error as e:
        raise ResultsError(f"{path}: not a CSV file ({e})") from None
    rows = []
    for n, values in enumerate(lines[1:], start=2):
        if len(values) != len(EPISODE_COLUMNS):
            raise ResultsError(f"{path}: line {n} has {len(values)} fields, expected {len(EPISODE_COLUMNS)}")
        row = dict(zip(EPISODE_COLUMNS, values))
        try:
            parse_row(row)
        except ValueError:
            raise ResultsError(f"{path}: line {n} is not a valid episode row: {','.join(values)}") from None
        rows.append(row)
    return rows


def read_summary(path: str | Path) -> list[dict]:
    """summary.csv -> typed rows (``nan`` where no episode succeeded)."""
    path = Path(path)
    if not path.is_file():
        raise ResultsError(f"{path}: no summary.csv (run arena_eval.run or arena_eval.suite with --out first)")
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != SUMMARY_COLUMNS:
            raise ResultsError(f"{path}: header is not {','.join(SUMMARY_COLUMNS)}")
        out = []
        for n, r in enumerate(reader, start=2):
            try:
                out.append({"planner": r["planner"], "map": r["map"], "obstacles": int(r["obstacles"]),
                            "speed": float(r["speed"]), "episodes": int(r["episodes"]),
                            "success_pct": float(r["success_pct"]),
                            "time_s": float(r["time_s"]) if r["time_s"] else math.nan,
                            "path_m": float(r["path_m"]) if r["path_m"] else math.nan,
                            "collisions": int(r["collisions"]), "replans_mean": float(r["replans_mean"])})
            except (TypeError, ValueError):
                raise ResultsError(f"{path}: line {n} is not a valid summary row") from None
    return out


def merged_summaries(parts: list[list[dict]], sources: list) -> list[dict]:
    """Summary rows of several results (e.g. one run per planner) as one list, in order.

    ResultsError when two sources hold the same cell (planner, map, obstacles, speed): which one
    to show would be a guess."""
    seen: dict[tuple, Any] = {}
    out = []
    for rows, src in zip(parts, sources):
        for r in rows:
            key = (r["planner"], r["map"], r["obstacles"], r["speed"])
            if key in seen:
                raise ResultsError(f"cell {'/'.join(map(str, key))} is in both {seen[key]} and {src}")
            seen[key] = src
            out.append(r)
    return out


def summary_text(summaries: Iterable[CellSummary]) -> str:
    """summary.csv content; an empty Time/Path field means no successful episode."""
    def num(x, nd):
        return "" if math.isnan(x) else f"{x:.{nd}f}"
    lines = [_csv_line(SUMMARY_COLUMNS)]
    for s in summaries:
        lines.append(_csv_line([s.planner, s.map, str(s.obstacles), fmt_float(s.speed), str(s.episodes),
                                f"{s.success_pct:.1f}", num(s.time_s, 2), num(s.path_m, 3), str(s.collisions),
                                f"{s.replans_mean:.2f}"]))
    return "".join(lines)


class ResultsWriter:
    """Writes one run's results directory; thread-unsafe, one writer per directory.

    ``plan`` lists the run's cells in order (episode order within a cell is by index).
    Without ``resume`` an existing non-empty episodes.csv is an error (nothing is
    overwritten); with it, the finished episodes are read and ``done(cell, k)`` says which
    to skip. Rows of cells outside the plan are an error: results of two different runs
    never mix silently.
    """

    def __init__(self, out_dir: str | Path, plan: Sequence[CellKey], resume: bool = False):
        self.dir = Path(out_dir)
        self.plan = list(plan)
        self._order = {c: i for i, c in enumerate(self.plan)}
        self.episodes_csv = self.dir / EPISODES_CSV
        self.summary_csv = self.dir / SUMMARY_CSV
        self.traj_dir = self.dir / TRAJECTORIES
        try:
            self.traj_dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ResultsError(f"{self.dir}: cannot create results directory ({e.strerror})") from None
        self._done: set[tuple] = set()
        rows: list[dict] = []
        if self.episodes_csv.is_file() and self.episodes_csv.stat().st_size > 0:
            rows = read_episodes(self.episodes_csv, repair=resume)
            if rows and not resume:
                raise ResultsError(f"{self.episodes_csv} holds {len(rows)} episodes: pass --resume to continue "
                                   f"that run, or another --out")
        cells = {(c.planner, c.map, c.obstacles, float(c.speed), c.seed) for c in self.plan}
        for r in rows:
            key = row_key(r)
            if key[:5] not in cells:
                raise ResultsError(f"{self.episodes_csv}: holds episodes of another run (planner={r['planner']} "
                                   f"map={r['map']} obstacles={r['obstacles']} speed={r['speed']} "
                                   f"seed={r['seed']}); use another --out")
            self._done.add(key)
        if not rows:
            _atomic_write(self.episodes_csv, _csv_line(EPISODE_COLUMNS))
        self._file = open(self.episodes_csv, "a", encoding="utf-8", newline="")

    @staticmethod
    def _key(cell: CellKey, episode: int) -> tuple:
        return (cell.planner, cell.map, cell.obstacles, float(cell.speed), cell.seed, int(episode))

    def done(self, cell: CellKey, episode: int) -> bool:
        return self._key(cell, episode) in self._done

    @property
    def finished(self) -> int:
        return len(self._done)

    def trajectory_path(self, cell: CellKey, episode: int) -> Path:
        return self.traj_dir / f"{cell.slug}_ep{episode}.json"

    def write(self, cell: CellKey, rec: EpisodeRecord) -> None:
        """Store one finished episode: its trajectory file first, then its row (fsync'ed)."""
        traj = rec.trajectory.copy()
        if len(traj):
            traj[:, 0] -= traj[0, 0]  # time from the episode start: independent of earlier episodes
        doc = {"planner": cell.planner, "map": cell.map, "obstacles": cell.obstacles, "speed": cell.speed,
               "seed": cell.seed, "episode": rec.episode, "scenario": rec.scenario, "reason": rec.reason,
               "success": rec.success, "collisions": rec.collisions,
               "start": list(rec.start) if rec.start is not None else None,
               "goal": list(rec.goal) if rec.goal is not None else None,
               "trajectory": [[round(float(v), 3) for v in row] for row in traj],
               "collision_positions": [[round(float(v), 3) for v in row] for row in rec.collision_positions]}
        _atomic_write(self.trajectory_path(cell, rec.episode), json.dumps(doc, separators=(",", ":")))
        row = episode_row(cell, rec)
        self._file.write(_csv_line([row[c] for c in EPISODE_COLUMNS]))
        self._file.flush()
        os.fsync(self._file.fileno())
        self._done.add(self._key(cell, rec.episode))

    def finish(self) -> list[CellSummary]:
        """Rewrite episodes.csv in plan order and write summary.csv; returns the summaries."""
        self._file.close()
        rows = read_episodes(self.episodes_csv)
        rows.sort(key=lambda r: (self._order.get(CellKey(r["planner"], r["map"], int(r["obstacles"]),
                                                         float(r["speed"]), int(r["seed"])), len(self._order)),
                                 int(r["episode"])))
        _atomic_write(self.episodes_csv, "".join(
            [_csv_line(EPISODE_COLUMNS)] + [_csv_line([r[c] for c in EPISODE_COLUMNS]) for r in rows]))
        summaries = aggregate([parse_row(r) for r in rows])
        _atomic_write(self.summary_csv, summary_text(summaries))
        return summaries

    def close(self) -> None:
        """Close without rewriting (an interrupted run: what is written stays)."""
        if not self._file.closed:
            self._file.close()
