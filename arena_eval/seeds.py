"""Episode seeds, derived the same way by every runner (headless, suite, ROS mode).

``episode_seed(suite_seed, cell_index, episode_index)`` is
``numpy.random.SeedSequence([suite_seed, cell_index, episode_index])``. The cell index is
the position of a scenario (map x obstacle count x speed) in the suite grid, *not*
counting the planner, so every planner of a suite meets the same episodes.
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
