"""Seeds: every rule that turns a seed into another seed, in one place (base layer).

- ``episode_seed(suite_seed, cell_index, episode_index)`` is
  ``numpy.random.SeedSequence([suite_seed, cell_index, episode_index])``, derived the same way
  by every runner (headless, suite, ROS mode). The cell index is the position of a scenario
  (map x obstacle count x speed) in the suite grid, *not* counting the planner, so every
  planner of a suite meets the same episodes.
- ``child(ss, *keys)``: the seed of a part of what ``ss`` seeds (the simulator's episode,
  obstacle and buffer streams, a training world's episode): ``ss``'s entropy with ``keys``
  appended to its spawn key. Derived, not spawned: spawning would change ``ss`` and make a
  second reset differ.
- ``as_seed_sequence`` (int or SeedSequence) and ``seed_json`` (how an ``episode_start`` event
  carries a seed).
"""
from __future__ import annotations

import numpy as np

from arena_sim.errors import ConfigError


def _check(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ConfigError(f"{name} = {value!r} must be a non-negative integer")
    return int(value)


def episode_seed(suite_seed: int, cell_index: int, episode_index: int) -> np.random.SeedSequence:
    """The seed of one episode; equal arguments give an equal (bit for bit) episode."""
    return np.random.SeedSequence([_check("seed", suite_seed), _check("cell_index", cell_index),
                                   _check("episode", episode_index)])


def as_seed_sequence(seed) -> np.random.SeedSequence:
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0:
        return np.random.SeedSequence(int(seed))
    raise ValueError(f"seed must be an int >= 0 or a numpy SeedSequence, got {seed!r}")


def child(ss: np.random.SeedSequence, *keys: int) -> np.random.SeedSequence:
    """``ss``'s entropy with ``keys`` appended to its spawn key (``ss`` itself is left unchanged)."""
    return np.random.SeedSequence(entropy=ss.entropy, spawn_key=tuple(ss.spawn_key) + tuple(keys))


def seed_json(ss: np.random.SeedSequence):
    """The seed as JSON (an ``episode_start`` event's ``seed``): the entropy, or
    ``{"entropy": ..., "spawn_key": [...]}`` for a derived seed."""
    ent = ss.entropy
    ent = int(ent) if isinstance(ent, (int, np.integer)) else [int(v) for v in ent]
    if ss.spawn_key:
        return {"entropy": ent, "spawn_key": [int(v) for v in ss.spawn_key]}
    return ent
