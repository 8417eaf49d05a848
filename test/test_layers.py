"""Imports run one way (README "Layout"): base -> simulator -> waypoint -> planners -> evaluator.

Every module's imports are read with ``ast`` (those inside functions and ``if TYPE_CHECKING``
blocks too), so a lazy import cannot hide an upward one. The launcher, ``arena_sim.bringup``,
composes the whole graph and alone may import anything.
"""
from __future__ import annotations

import ast
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
# Bottom to top: a package may import its own modules and those of the packages below it.
LAYERS = ("arena_sim", "arena_waypoint", "arena_planners", "arena_eval")
LAUNCHER = "arena_sim.bringup"
# The base inside arena_sim: what every package may use, importing nothing of the simulator.
# The grid map type (world, with its distance field) is part of it: the codec decodes /map into it.
BASE = frozenset("arena_sim." + m for m in (
    "errors", "params", "types", "events", "seeds", "codec", "cdr", "wire_values", "node_toolkit", "world",
    "distance_field"))


def _module(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_module(name: str, root: Path) -> bool:
    p = root.joinpath(*name.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def imports(path: Path, root: Path) -> list[tuple[int, str, str]]:
    """(line, imported module, source line) for every import in the file, at any depth.

    ``from pkg import name`` counts as importing ``pkg.name`` when that is a module, else ``pkg``.
    """
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines()
    me = _module(path, root)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(text, str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the module's package upwards
                up = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                base = ".".join(up + ([base] if base else []))
            targets = [f"{base}.{a.name}" if _is_module(f"{base}.{a.name}", root) else base for a in node.names]
        else:
            continue
        for t in dict.fromkeys(targets):
            out.append((node.lineno, t, lines[node.lineno - 1].strip()))
    return out


def violations(root: Path = REPO_ROOT) -> list[str]:
    """Every import that breaks the layering, as ``file:line: import -- why``."""
    rank = {p: i for i, p in enumerate(LAYERS)}
    found, edges = [], {}
    for pkg in LAYERS:
        for path in sorted((root / pkg).rglob("*.py")):
            me = _module(path, root)
            if me == LAUNCHER:
                continue
            where = path.relative_to(root).as_posix()
            for line, target, src in imports(path, root):
                other = target.split(".")[0]
                if other not in rank:
                    continue  # not ours (numpy, rclpy, ...)
                if other != pkg:
                    edges.setdefault((pkg, other), f"{where}:{line}: {src}")
                if rank[other] > rank[pkg]:
                    found.append(f"{where}:{line}: {src} -- {pkg} (layer {rank[pkg]}) imports {other} "
                                 f"(layer {rank[other]}), which sits above it")
                if me in BASE and other == "arena_sim" and target != "arena_sim" and target not in BASE:
                    found.append(f"{where}:{line}: {src} -- the base module {me} imports {target}, which is "
                                 "not in the base")
    for (a, b), first in sorted(edges.items()):
        if a < b and (b, a) in edges:
            found.append(f"{a} and {b} import each other: {first}; and {edges[(b, a)]}")
    return found


def test_no_import_runs_upward_and_no_two_packages_import_each_other():
    bad = violations()
    assert not bad, "imports against the layering (README 'Layout'):\n" + "\n".join(bad)


def test_the_check_reads_lazy_imports_and_names_file_and_import(tmp_path):
    """The check itself: an import inside a function, a relative import and a cycle are all caught."""
    for pkg in LAYERS:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "arena_sim" / "errors.py").write_text("")
    (tmp_path / "arena_sim" / "bringup.py").write_text("import arena_eval\n")  # the launcher may
    (tmp_path / "arena_sim" / "types.py").write_text("from . import simulation\n")
    (tmp_path / "arena_sim" / "simulation.py").write_text(
        "from arena_sim import errors\n\n\ndef f():\n    from arena_eval.seeds import episode_seed\n")
    (tmp_path / "arena_eval" / "seeds.py").write_text("from arena_sim.simulation import f\n")
    bad = violations(tmp_path)
    assert len(bad) == 3, bad
    assert bad[0].startswith("arena_sim/simulation.py:5: from arena_eval.seeds import episode_seed -- arena_sim")
    assert bad[1].startswith("arena_sim/types.py:1: from . import simulation -- the base module arena_sim.types")
    assert bad[2].startswith("arena_eval and arena_sim import each other: arena_eval/seeds.py:1")
