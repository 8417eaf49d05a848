"""The local-planner interface and its registry (Nav2-style plugins, hosted by name).

A planner is pure math: it never imports rclpy. ``make_planner("dwa")`` builds one from
params/robot.yaml and its own parameter file ``params/<name>.yaml`` (node section
``local_planner``), the same files the generic node reads. Third-party planners register
with ``@register("name")`` or the ``arena.local_planners`` entry-point group.
"""
from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, ClassVar

from arena_sim.errors import ConfigError
from arena_sim.params import PARAMS_DIR, from_mapping, node_section
from arena_sim.types import Observation, RobotParams

PARAMS_NODE = "local_planner"

# Built-in planners, imported only when asked for (drl pulls in torch, mpc casadi).
BUILTIN = {
    "dwa": "arena_planners.dwa",
    "mpc": "arena_planners.mpc",
    "teb": "arena_planners.teb",
    "drl": "arena_planners.drl.planner",
    "cadrl": "arena_planners.cadrl.planner",
}

_REGISTRY: dict[str, type["LocalPlanner"]] = {}


@dataclass(frozen=True)
class NoParams:
    pass


class LocalPlanner(ABC):
    """``reset()`` at each episode start; ``compute(obs) -> (v, w)`` once per control step.

    ``obs.subgoal`` and ``obs.local_plan`` are always set when ``compute`` is called.
    Subclasses set ``Params`` (a frozen dataclass validated by arena_sim.params) and
    ``needs_obstacles = True`` if they read ground-truth ``obs.obstacles``.
    ``self.failures`` counts solver failures answered with a safe fallback command.
    Planners that keep clear of scan hits name their margin parameter in ``margin_param``;
    ``keep_out`` is then robot radius + that margin, so it follows params/robot.yaml.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type] = NoParams
    needs_obstacles: ClassVar[bool] = False
    margin_param: ClassVar[str] = ""

    def __init__(self, robot: RobotParams, params: Any = None):
        self.robot = robot
        self.params = params if params is not None else self.Params()
        self.failures = 0

    @property
    def keep_out(self) -> float:
        """Robot radius + the ``margin_param`` margin: the distance from the robot's centre that
        the planner keeps from every scan hit [m]."""
        if not self.margin_param:
            raise AttributeError(f"planner '{self.name}' keeps no margin from scan hits")
        return self.robot.radius + getattr(self.params, self.margin_param)

    def reset(self) -> None:
        """Forget per-episode state (warm starts, memory)."""

    @abstractmethod
    def compute(self, obs: Observation) -> tuple[float, float]:
        """The command (v [m/s], w [rad/s]) for this observation, within the robot limits."""


def register(name: str):
    def deco(cls):
        cls.name = name
        _REGISTRY[name] = cls
        return cls
    return deco


def available() -> list[str]:
    names = set(BUILTIN) | set(_REGISTRY)
    names |= {ep.name for ep in entry_points(group="arena.local_planners")}
    return sorted(names)


def planner_class(name: str) -> type[LocalPlanner]:
    if name not in _REGISTRY:
        if name in BUILTIN:
            try:
                importlib.import_module(BUILTIN[name])
            except ModuleNotFoundError as e:
                if e.name and e.name.startswith(BUILTIN[name].rsplit(".", 1)[0]):
                    raise ConfigError(f"planner '{name}' is not implemented yet") from None
                raise
        else:
            for ep in entry_points(group="arena.local_planners"):
                if ep.name == name:
                    ep.load()
    if name not in _REGISTRY:
        raise ConfigError(f"unknown planner '{name}' (available: {', '.join(available())})")
    return _REGISTRY[name]


def params_file(name: str) -> Path:
    return PARAMS_DIR / f"{name}.yaml"


def load_planner_params(name: str, path: str | Path | None = None, overrides: dict | None = None):
    cls = planner_class(name)
    path = Path(path) if path is not None else params_file(name)
    mapping = node_section(path, PARAMS_NODE) if path.is_file() else {}
    mapping.pop("planner", None)
    if overrides:
        mapping.update(overrides)
    return from_mapping(cls.Params, mapping, str(path))


def make_planner(name: str, robot: RobotParams | None = None, params_path: str | Path | None = None,
                 overrides: dict | None = None) -> LocalPlanner:
    """Build planner ``name`` from its parameter file (validated)."""
    cls = planner_class(name)
    robot = robot if robot is not None else RobotParams.load()
    return cls(robot, load_planner_params(name, params_path, overrides))
