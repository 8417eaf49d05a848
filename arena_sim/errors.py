"""Errors from outside input (files, parameters, scenarios, goals).

Every entry point catches ``ArenaError`` and prints its one-line message instead of a
traceback: the message names the file, the key, the value and what is allowed.
"""


class ArenaError(Exception):
    """Base of every error a user can act on."""


class ConfigError(ArenaError):
    """A parameter file, key, type or value is wrong."""


class MapError(ArenaError):
    """A map YAML or image is missing or malformed."""


class ScenarioError(ArenaError):
    """A scenario is malformed or impossible on its map."""


class PlanningError(ArenaError):
    """A goal cannot be reached (no path in the inflated grid)."""
