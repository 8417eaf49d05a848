"""Every ``python -m arena_...`` command line README shows is accepted by that command's parser.

Each command is taken from README's code (inline spans and blocks), its placeholders (DIR, N,
NAME, ...) filled with tiny values, and handed to the module's ``main`` with ``parse_args``
stopped right after a successful parse: the test proves the options as written, in the order
written, without running a suite (issue 17: README's ``topic list --domain-id N`` was refused).
"""
from __future__ import annotations

import argparse
import importlib
import re
import shlex

import pytest

from arena_sim.params import REPO_ROOT

PLACEHOLDERS = {"N": "1", "K": "0", "S": "1", "F": "1.0", "M_PER_S": "0.2", "TOPIC": "/odom", "T": "5.0"}


def readme_commands() -> list[str]:
    text = (REPO_ROOT / "README.md").read_text()
    code = re.findall(r"```[a-z]*\n(.*?)```", text, flags=re.S)
    spans = re.findall(r"`([^`\n]+(?:\n[^`\n]+)?)`", re.sub(r"```.*?```", "", text, flags=re.S))
    pieces = [ln for block in code for ln in block.splitlines()] + spans
    found = []
    for piece in pieces:
        for part in " ".join(piece.split()).split("&&"):
            part = part.split("  #")[0].split(" # ")[0].strip()
            m = re.search(r"python -m (arena_[a-z_.]+)(.*)", part)
            if m:
                found.extend(_alternatives(m.group(1), m.group(2)))
    return sorted(set(found))


def _alternatives(module: str, rest: str) -> list[str]:
    """``topic list\\|echo TOPIC\\|hz TOPIC --domain-id N`` -> one command per alternative, each
    with the options written after the last one."""
    if "\\|" not in rest:
        return [f"{module} {rest.strip()}".strip()]
    alts = rest.split("\\|")
    last = alts[-1].split()
    cut = next((i for i, tok in enumerate(last) if tok.startswith("--")), len(last))
    options = " ".join(last[cut:])
    return [f"{module} {' '.join(a.split()[:cut] if a is alts[-1] else a.split())} {options}".strip() for a in alts]


def _argv(command: str, tmp: str) -> tuple[str, list[str]]:
    module, *args = shlex.split(command.replace("[", " ").replace("]", " "))
    out = []
    for tok in args:
        if tok in ("...", "opts"):
            continue
        tok = tok.removesuffix(",...")
        tok = re.sub(r"\b[A-Z][A-Z0-9_]*\b", lambda m: PLACEHOLDERS.get(m.group(0), "x"), tok)
        out.append(tok.replace("x/", tmp + "/") if tok.startswith("x/") else (tmp if tok == "x" else tok))
    return module, out


class Parsed(Exception):
    pass


COMMANDS = readme_commands()


def test_readme_shows_the_main_commands():
    modules = {c.split()[0] for c in COMMANDS}
    assert {"arena_sim.bringup", "arena_eval.run", "arena_eval.suite", "arena_eval.tables", "arena_eval.plots",
            "arena_planners.drl.train", "arena_eval.select", "arena_sim.topic", "arena_eval.drill",
            "arena_eval.replay"} <= modules


@pytest.mark.parametrize("command", COMMANDS)
def test_readme_command_parses(command, tmp_path, monkeypatch):
    module, argv = _argv(command, str(tmp_path))
    original = argparse.ArgumentParser.parse_args

    def parse_then_stop(self, args=None, namespace=None):
        original(self, args, namespace)
        raise Parsed

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse_then_stop)
    main = importlib.import_module(module).main
    with pytest.raises(Parsed):
        try:
            main(argv)
        except SystemExit as e:
            pytest.fail(f"`python -m {command}` as {argv}: the parser refused it (exit {e.code})")
