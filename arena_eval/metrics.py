"""Per-episode metrics from the event stream, and their aggregation into the paper's columns.

Events (``"schema": "arena.event/1"``, see ARCHITECTURE.md) arrive one by one, as dicts or
as JSON strings (the payload of /arena/events). ``EpisodeCollector.feed`` validates each
one; a malformed event is logged and skipped, never raised, so a consumer keeps running.
Time to goal, path length and collisions come from ``episode_end`` (the simulator core
computes them, so no metric depends on a subscriber keeping up); replans are the
``replan`` events of that episode.

Success follows the paper: the goal reached with fewer than 2 collisions before the
180 s timeout. Aggregation per planner x map x obstacles x speed gives Time [s] and
Path [m] as means over the successful episodes, Collisions as the total over the cell's
episodes, and Success [%].
"""
from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator, Mapping

import numpy as np

from arena_sim.events import MalformedEvent, validate_event

TIMEOUT_S = 180.0  # the paper's episode limit
MAX_COLLISIONS = 2  # success needs fewer collisions than this

log = logging.getLogger("arena_eval.metrics")


def parse_event(event: Any) -> dict:
    """Validate one event (a dict or its JSON text) against arena.event/1 and return it as a dict.

    Raises ``MalformedEvent`` naming the first problem: bad JSON, or a flaw that
    ``arena_sim.events.validate_event`` finds (not an object, wrong schema, unknown type,
    a missing key, a key of the wrong type/value).
    """
    if isinstance(event, (bytes, bytearray)):
        event = event.decode("utf-8", errors="replace")
    if isinstance(event, str):
        try:
            event = json.loads(event)
        except json.JSONDecodeError as e:
            raise MalformedEvent(f"not valid JSON ({e.msg} at position {e.pos})") from None
    return validate_event(event)


# --- one episode ------------------------------------------------------------------------
def is_success(reason: str, collisions: int, time_s: float, timeout_s: float = TIMEOUT_S) -> bool:
    """The paper's success: goal reached with fewer than 2 collisions within the timeout."""
    return reason == "goal" and collisions < MAX_COLLISIONS and time_s <= timeout_s


@dataclass(frozen=True, eq=False)
class EpisodeRecord:
    """Metrics of one finished episode (SI units; positions in the map frame)."""

    episode: int
    reason: str
    success: bool
    time_s: float  # time to goal (or to the end), s
    path_m: float  # length of the driven path, m
    collisions: int
    replans: int
    stamp: int  # sim time of the episode end, ns
    seed: Any = None
    scenario: str | None = None
    start: tuple | None = None  # (x, y, theta)
    goal: tuple | None = None  # (x, y)
    trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # (T, 4) t_s, x, y, theta
    collision_positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (C, 2)


class EpisodeCollector:
    """Consumes events one at a time and returns each finished episode's ``EpisodeRecord``.

    Replans are counted per episode index between its ``episode_start`` and
    ``episode_end``, also those that arrive before the start but are stamped after it; a new
    ``episode_start`` reopens an index (suites restart numbering per cell). Malformed events, a
    duplicate ``episode_end`` and late replans are logged and skipped; ``errors`` counts the
    rejected ones.
    """

    def __init__(self, timeout_s: float = TIMEOUT_S, logger=None):
        """``logger``: anything with ``error(str)`` (a ``logging.Logger`` or a node's
        ``get_logger()``); default the ``arena_eval.metrics`` logger."""
        self.timeout_s = timeout_s
        self.log = logger or log
        self.errors = 0
        self.suite_end: dict | None = None
        self._open: dict[int, dict] = {}  # episode -> {"start": event|None, "replans": int}
        self._ended: set[int] = set()

    def _reject(self, msg: str) -> None:
        self.errors += 1
        self.log.error(f"skipping event: {msg}")  # one string: rclpy loggers take no %-args

    def feed(self, event: Any) -> EpisodeRecord | None:
        """Take one event; return the record when it ends an episode, else None."""
        try:
            ev = parse_event(event)
        except MalformedEvent as e:
            self._reject(str(e))
            return None
        etype = ev["type"]
        if etype == "suite_end":
            self.suite_end = ev
            return None
        k = int(ev["episode"])
        if etype == "episode_start":
            # Replans that came first (another publisher's events are not ordered against the
            # simulator's) belong to this start if stamped at or after it.
            early = self._open.get(k, {}).get("early", []) if k not in self._ended else []
            self._open[k] = {"start": ev, "replans": sum(1 for s in early if s >= int(ev["stamp"]))}
            self._ended.discard(k)
            return None
        if k in self._ended:
            self._reject(f"{etype} event for episode {k}, which already ended")
            return None
        state = self._open.setdefault(k, {"start": None, "replans": 0})
        if etype == "replan":
            if state["start"] is None:
                state.setdefault("early", []).append(int(ev["stamp"]))
            state["replans"] += 1
            return None
        if etype == "collision":
            return None  # counted by the simulator core in episode_end
        # episode_end
        del self._open[k]
        self._ended.add(k)
        start = state["start"] or {}
        collisions = int(ev["collisions"])
        time_s = float(ev["time_s"])
        return EpisodeRecord(
            episode=k, reason=ev["reason"], success=is_success(ev["reason"], collisions, time_s, self.timeout_s),
            time_s=time_s, path_m=float(ev["path_m"]), collisions=collisions, replans=state["replans"],
            stamp=int(ev["stamp"]), seed=start.get("seed"), scenario=start.get("scenario"),
            start=tuple(start["start"]) if "start" in start else None,
            goal=tuple(start["goal"]) if "goal" in start else None,
            trajectory=np.asarray(ev["trajectory"], dtype=float).reshape(-1, 4),
            collision_positions=np.asarray(ev.get("collision_positions", []), dtype=float).reshape(-1, 2))

    def consume(self, events: Iterable[Any]) -> Iterator[EpisodeRecord]:
        """Feed every event; yield the records of the episodes that end."""
        for ev in events:
            rec = self.feed(ev)
            if rec is not None:
                yield rec


# --- aggregation ------------------------------------------------------------------------
CELL_KEYS = ("planner", "map", "obstacles", "speed")


@dataclass(frozen=True)
class CellSummary:
    """The paper's columns for one planner x map x obstacles x speed cell."""

    planner: str
    map: str
    obstacles: int
    speed: float
    episodes: int
    success_pct: float  # Success [%]
    time_s: float  # Time [s], mean over successful episodes (nan if none)
    path_m: float  # Path [m], mean over successful episodes (nan if none)
    collisions: int  # Collisions, total over the cell's episodes
    replans_mean: float  # mean replans per episode


def _get(row: Any, key: str) -> Any:
    return row[key] if isinstance(row, Mapping) else getattr(row, key)


def aggregate(rows: Iterable[Any]) -> list[CellSummary]:
    """Per-cell summaries of episode rows (mappings or objects with the episodes.csv columns).

    Cells appear in the order of their first row.
    """
    cells: dict[tuple, list] = {}
    for r in rows:
        key = (str(_get(r, "planner")), str(_get(r, "map")), int(_get(r, "obstacles")), float(_get(r, "speed")))
        cells.setdefault(key, []).append(r)
    out = []
    for (planner, map_, obstacles, speed), rs in cells.items():
        success = np.array([bool(_get(r, "success")) for r in rs])
        times = np.array([float(_get(r, "time_s")) for r in rs])
        paths = np.array([float(_get(r, "path_m")) for r in rs])
        ok = success.any()
        out.append(CellSummary(
            planner=planner, map=map_, obstacles=obstacles, speed=speed, episodes=len(rs),
            success_pct=100.0 * success.mean(),
            time_s=float(times[success].mean()) if ok else math.nan,
            path_m=float(paths[success].mean()) if ok else math.nan,
            collisions=int(sum(int(_get(r, "collisions")) for r in rs)),
            replans_mean=float(np.mean([int(_get(r, "replans")) for r in rs]))))
    return out
