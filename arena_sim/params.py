"""ROS 2 parameter files -> frozen dataclasses, validated.

A parameter file looks like ``node_name: {ros__parameters: {key: value}}``. Headless mode
reads the same files as the nodes. ``load_params`` checks every key against a dataclass:
unknown keys, wrong types and out-of-range values raise ``ConfigError`` naming the file,
the key and what is allowed. Ranges are declared in the dataclass field metadata:
``field(default=..., metadata={"range": (lo, hi)})`` or ``{"choices": (...)}``.
"""
from __future__ import annotations

import dataclasses
import re
import typing
from pathlib import Path
from typing import Any, Mapping, TypeVar

import yaml

from arena_sim.errors import ConfigError

REPO_ROOT = Path(__file__).resolve().parents[1]
PARAMS_DIR = REPO_ROOT / "params"
MAPS_DIR = REPO_ROOT / "maps"

T = TypeVar("T")


class YamlLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads YAML 1.2 floats: ``1e-4`` is a number (as for rcl's
    parameter parser), not the string YAML 1.1 makes of it (no dot)."""


YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def read_yaml(path: str | Path, what: str = "file") -> Any:
    """Load a YAML file (``YamlLoader``), turning every failure into a one-line ``ConfigError``."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: {what} not found")
    try:
        with open(path, encoding="utf-8") as f:
            return yaml.load(f, Loader=YamlLoader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML{where}: {getattr(e, 'problem', e)}") from None


def parse_scalar(text: str) -> Any:
    """A value given on a command line (``--set``, ``--planner-param``), read as YAML
    (``YamlLoader``: ``tol=1e-4`` is a number). yaml.YAMLError for text that is not YAML."""
    return yaml.load(text, Loader=YamlLoader) if text.strip() else ""


def parse_param_overrides(items: list[str], option: str = "--planner-param",
                          where: str = "params/<planner>.yaml") -> tuple[tuple[str, object], ...]:
    """``KEY=VALUE`` strings (a command line's) -> ((key, value), ...), values read as YAML scalars.

    ConfigError for an item without ``=`` or key, or a value that is not YAML; whether the key
    exists is checked by whoever loads the parameters (e.g. ``arena_planners.base.load_planner_params``).
    """
    out = []
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{option} {item!r}: expected KEY=VALUE (a key of {where})")
        try:
            out.append((key.strip(), parse_scalar(value)))
        except yaml.YAMLError:
            raise ConfigError(f"{option} {item!r}: the value is not a YAML scalar") from None
    return tuple(out)


def node_section(path: str | Path, node_name: str) -> dict:
    """The ``ros__parameters`` mapping of ``node_name`` in a ROS 2 parameter file."""
    data = read_yaml(path, "parameter file")
    if not isinstance(data, dict) or node_name not in data:
        raise ConfigError(f"{path}: expected a top-level key '{node_name}' with 'ros__parameters'")
    section = data[node_name]
    if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
        raise ConfigError(f"{path}: '{node_name}' must contain a 'ros__parameters' mapping")
    return dict(section["ros__parameters"])


def _type_ok(value: Any, tp: Any) -> tuple[bool, Any]:
    """Check/convert one value against a field type. Returns (ok, converted)."""
    origin = typing.get_origin(tp)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False, value
        return True, float(value)
    if tp is int:
        return (isinstance(value, int) and not isinstance(value, bool)), value
    if tp is bool:
        return isinstance(value, bool), value
    if tp is str:
        return isinstance(value, str), value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            return False, value
        if len(args) == 2 and args[1] is Ellipsis:
            items = [_type_ok(v, args[0]) for v in value]
        elif len(args) == len(value):
            items = [_type_ok(v, a) for v, a in zip(value, args)]
        else:
            return False, value
        if not all(ok for ok, _ in items):
            return False, value
        return True, tuple(v for _, v in items)
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>":
        for a in typing.get_args(tp):
            if a is type(None) and value is None:
                return True, None
            if a is not type(None):
                ok, v = _type_ok(value, a)
                if ok:
                    return True, v
        return False, value
    return True, value


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def from_mapping(cls: type[T], mapping: Mapping[str, Any], source: str = "<parameters>") -> T:
    """Build dataclass ``cls`` from ``mapping``; defaults fill missing keys.

    Raises ``ConfigError`` naming ``source``, the key and the allowed values.
    """
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"{source}: expected a mapping of parameters, got {type(mapping).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(mapping) - set(fields))
    if unknown:
        raise ConfigError(f"{source}: unknown key '{unknown[0]}' (allowed: {', '.join(sorted(fields))})")
    values = {}
    for name, value in mapping.items():
        f, tp = fields[name], hints[name]
        ok, conv = _type_ok(value, tp)
        if not ok:
            raise ConfigError(f"{source}: key '{name}' = {value!r} must be of type {_type_name(tp)}")
        rng = f.metadata.get("range")
        if rng is not None and conv is not None:
            lo, hi = rng
            items = conv if isinstance(conv, tuple) else (conv,)
            for item in items:
                if (lo is not None and item < lo) or (hi is not None and item > hi):
                    raise ConfigError(f"{source}: key '{name}' = {value!r} out of range [{lo}, {hi}]")
        choices = f.metadata.get("choices")
        if choices is not None and conv not in choices:
            raise ConfigError(f"{source}: key '{name}' = {value!r} must be one of {', '.join(map(str, choices))}")
        values[name] = conv
    try:
        obj = cls(**values)
    except (TypeError, ValueError) as e:  # __post_init__ cross-field checks
        raise ConfigError(f"{source}: {e}") from None
    return obj


def load_params(cls: type[T], path: str | Path, node_name: str, overrides: Mapping[str, Any] | None = None) -> T:
    """Load ``cls`` from the ``node_name`` section of a parameter file, then apply overrides."""
    mapping = node_section(path, node_name)
    if overrides:
        mapping.update(overrides)
    return from_mapping(cls, mapping, str(path))


def param(default: Any, lo: Any = None, hi: Any = None, choices: tuple | None = None, help: str = "") -> Any:
    """A dataclass field with a validated range or choices and a one-line help."""
    meta: dict[str, Any] = {"help": help}
    if lo is not None or hi is not None:
        meta["range"] = (lo, hi)
    if choices is not None:
        meta["choices"] = choices
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda: default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def to_mapping(obj: Any) -> dict:
    """Dataclass -> plain dict (tuples as lists), for writing parameter files and configs."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out
