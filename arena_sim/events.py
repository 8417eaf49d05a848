"""The event contract ``arena.event/1`` (the payload of /arena/events), without ROS.

One JSON object per event: ``schema``, ``type`` and the keys of its type (ARCHITECTURE.md).
Producers build every event with the builders below (``episode_start_event`` ...
``suite_end_event``), so each type's keys and their order are written once.
The codec checks every event it encodes or decodes here, and the evaluator core checks
every event it consumes here, so producers and consumers agree on one contract. Extra
keys are allowed (a producer may extend the contract); required keys must be present and
valid, optional keys valid when present.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

EVENT_SCHEMA = "arena.event/1"
END_REASONS = ("goal", "timeout", "stalled", "aborted", "collision")
REPLAN_REASONS = ("no_intersection", "off_course", "stuck")
COLLISION_WITH = ("wall", "obstacle")


class MalformedEvent(ValueError):
    """An event that does not follow arena.event/1 (the message names the key, the value and
    what is allowed)."""


# --- value checks -------------------------------------------------------------------------
def _is_int(v: Any) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return (isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
            and math.isfinite(float(v)))


def _is_count(v: Any) -> bool:
    return _is_int(v) and v >= 0


def _is_vec(v: Any, n: int) -> bool:
    return isinstance(v, (list, tuple)) and len(v) == n and all(_is_num(a) for a in v)


def _is_rows(v: Any, n: int) -> bool:
    return isinstance(v, (list, tuple)) and all(_is_vec(row, n) for row in v)


def _is_seed(v: Any) -> bool:
    """What arena_sim.seeds.seed_json writes: an integer, a list of integers (the entropy),
    or a spawned SeedSequence ``{"entropy": ..., "spawn_key": [...]}``; or a string."""
    def entropy(e):
        return _is_count(e) or (isinstance(e, (list, tuple)) and all(_is_count(x) for x in e))
    if isinstance(v, Mapping):
        key = v.get("spawn_key", [])
        return entropy(v.get("entropy")) and isinstance(key, (list, tuple)) and all(_is_count(x) for x in key)
    return entropy(v) or isinstance(v, str)


@dataclass(frozen=True)
class Rule:
    """A key's check and, for the error message, what the key must be."""

    ok: Callable[[Any], bool]
    allowed: str


def _one_of(choices: tuple[str, ...]) -> Rule:
    return Rule(lambda v: isinstance(v, str) and v in choices, "one of " + ", ".join(choices))


COUNT = Rule(_is_count, "an integer >= 0")
STAMP = Rule(_is_count, "integer nanoseconds >= 0")
NONNEG = Rule(lambda v: _is_num(v) and v >= 0, "a finite number >= 0")
XY = Rule(lambda v: _is_vec(v, 2), "[x, y] (finite numbers)")

# type -> {required key: rule}, in the order they are checked.
EVENT_KEYS: dict[str, dict[str, Rule]] = {
    "episode_start": {"episode": COUNT, "scenario": Rule(lambda v: isinstance(v, str), "a string"),
                      "seed": Rule(_is_seed, "an integer, a list of integers, a string or {entropy, spawn_key}"),
                      "start": Rule(lambda v: _is_vec(v, 3), "[x, y, theta] (finite numbers)"), "goal": XY,
                      "stamp": STAMP},
    "collision": {"episode": COUNT, "stamp": STAMP, "with": _one_of(COLLISION_WITH),
                  "id": Rule(lambda v: _is_int(v) and v >= -1, "an integer >= -1 (obstacle index, -1 for a wall)"),
                  "position": XY},
    "replan": {"episode": COUNT, "stamp": STAMP, "reason": _one_of(REPLAN_REASONS)},
    "episode_end": {"episode": COUNT, "stamp": STAMP, "reason": _one_of(END_REASONS), "time_s": NONNEG,
                    "path_m": NONNEG, "collisions": COUNT,
                    "trajectory": Rule(lambda v: _is_rows(v, 4), "a list of [t_s, x, y, theta] rows")},
    "suite_end": {"episodes": COUNT, "stamp": STAMP},
}
# type -> {optional key: rule}: checked when present.
OPTIONAL_KEYS: dict[str, dict[str, Rule]] = {
    "episode_end": {"collision_positions": Rule(lambda v: _is_rows(v, 2), "a list of [x, y] rows")},
}


# --- builders (one per type; the keys in the order above) ------------------------------------
def episode_start_event(episode: int, scenario: str, seed, start, goal, stamp: int) -> dict:
    """``seed``: as ``arena_sim.seeds.seed_json`` writes it; ``start`` (x, y, theta), ``goal`` (x, y)."""
    return {"schema": EVENT_SCHEMA, "type": "episode_start", "episode": int(episode), "scenario": scenario,
            "seed": seed, "start": [float(v) for v in start], "goal": [float(v) for v in goal], "stamp": int(stamp)}


def collision_event(episode: int, stamp: int, with_: str, id_: int, position) -> dict:
    """``with_``: wall (``id_`` -1) or obstacle (``id_`` its index); ``position``: the robot's (x, y)."""
    return {"schema": EVENT_SCHEMA, "type": "collision", "episode": int(episode), "stamp": int(stamp),
            "with": with_, "id": int(id_), "position": [float(v) for v in position]}


def replan_event(episode: int, stamp: int, reason: str) -> dict:
    """The ``replan`` event the waypoint side emits (the headless loop and the waypoint node)."""
    return {"schema": EVENT_SCHEMA, "type": "replan", "episode": int(episode), "stamp": int(stamp),
            "reason": reason}


def episode_end_event(episode: int, stamp: int, reason: str, time_s: float, path_m: float, collisions: int,
                      trajectory: list, collision_positions: list | None = None) -> dict:
    """``trajectory``: [t_s, x, y, theta] rows; ``collision_positions`` ([x, y] rows) is optional."""
    ev = {"schema": EVENT_SCHEMA, "type": "episode_end", "episode": int(episode), "stamp": int(stamp),
          "reason": reason, "time_s": float(time_s), "path_m": float(path_m), "collisions": int(collisions),
          "trajectory": trajectory}
    if collision_positions is not None:
        ev["collision_positions"] = collision_positions
    return ev


def suite_end_event(episodes: int, stamp: int) -> dict:
    return {"schema": EVENT_SCHEMA, "type": "suite_end", "episodes": int(episodes), "stamp": int(stamp)}


def validate_event(ev: Any) -> dict:
    """Check one decoded event (a mapping) against arena.event/1 and return it as a dict.

    Raises ``MalformedEvent`` naming the first flaw: not a mapping, wrong schema, unknown
    type, a missing key, or a key of the wrong type or value (value shown, at most 60 chars).
    """
    if not isinstance(ev, Mapping):
        raise MalformedEvent(f"event must be a JSON object, got {type(ev).__name__}")
    if ev.get("schema") != EVENT_SCHEMA:
        raise MalformedEvent(f"event schema {ev.get('schema')!r} is not '{EVENT_SCHEMA}'")
    typ = ev.get("type")
    if typ not in EVENT_KEYS:
        raise MalformedEvent(f"event type {typ!r} is not one of {', '.join(EVENT_KEYS)}")
    required = EVENT_KEYS[typ]
    for key in required:
        if key not in ev:
            raise MalformedEvent(f"'{typ}' event is missing key '{key}'")
    optional = {k: r for k, r in OPTIONAL_KEYS.get(typ, {}).items() if k in ev}
    for key, rule in {**required, **optional}.items():
        if not rule.ok(ev[key]):
            shown = repr(ev[key])
            shown = shown if len(shown) <= 60 else shown[:57] + "..."
            raise MalformedEvent(f"'{typ}' event: key '{key}' = {shown} must be {rule.allowed}")
    return dict(ev)
