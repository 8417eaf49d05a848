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


def one_line(text: object) -> str:
    """``text`` as one line of printable characters, as every entry point prints its errors:
    line breaks become spaces, and control characters echoed from input (a terminal's escape
    sequences in a file name or a YAML value) are shown escaped (``\\x1b``), never acted on."""
    lines = (ln.strip() for ln in str(text).splitlines())
    joined = " ".join(ln for ln in lines if ln)
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in joined)
