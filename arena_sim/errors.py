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


def is_interrupt(error: BaseException) -> bool:
    """Whether ``error`` is a Ctrl-C: a KeyboardInterrupt, or an error raised because of one.

    A KeyboardInterrupt that lands inside a call of a numba-compiled function comes out as a
    ``SystemError`` ("... returned a result with an exception set") caused by it; entry points
    treat that as the Ctrl-C it is (finished results kept, exit 130), never as a crash.
    """
    seen: set[int] = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False
