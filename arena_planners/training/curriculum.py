"""Curriculum training: stages of increasing difficulty, moved by the rolling success rate.

A stage is a number of dynamic obstacles, their speed (m/s), a number of static boxes and the most
interior walls a training world may have (stage 0 of the default curriculum is an empty room, where
the agent first learns to follow the subgoal). The
agent moves up one stage when the success rate over the last ``window`` episodes *of the current
stage* passes ``up_threshold`` and down one stage when it falls below ``down_threshold`` (the
paper spawns more obstacles once a success threshold is reached and fewer if the success rate is
low). After a change the window starts empty, so every decision rests on ``window`` episodes
played at one stage. Every change is handed to ``log`` and kept in ``changes``.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Callable

from arena_sim.params import param


@dataclass(frozen=True)
class CurriculumParams:
    stage_obstacles: tuple[int, ...] = param((0, 2, 4, 6, 8, 10, 12), 0, 200, help="dynamic obstacles per stage")
    stage_speeds: tuple[float, ...] = param((0.0, 0.1, 0.15, 0.2, 0.25, 0.3, 0.3), 0.0, 5.0,
                                            help="dynamic obstacle speed per stage [m/s]")
    stage_boxes: tuple[int, ...] = param((0, 1, 2, 3, 4, 4, 5), 0, 100, help="static boxes per stage")
    stage_walls: tuple[int, ...] = param((0, 2, 4, 5, 5, 5, 5), 0, 100, help="most interior walls per stage")
    start_stage: int = param(0, 0, 100, help="stage of the first episodes")
    window: int = param(200, 1, 100000, help="episodes in the rolling success rate")
    up_threshold: float = param(0.85, 0.0, 1.0, help="rolling success above which the stage goes up")
    down_threshold: float = param(0.5, 0.0, 1.0, help="rolling success below which the stage goes down")

    def __post_init__(self):
        n = len(self.stage_obstacles)
        lengths = (n, len(self.stage_speeds), len(self.stage_boxes), len(self.stage_walls))
        if n == 0 or len(set(lengths)) != 1:
            raise ValueError(f"stage_obstacles, stage_speeds, stage_boxes and stage_walls must have the same non-zero "
                             f"length (got {', '.join(map(str, lengths))})")
        if self.start_stage >= n:
            raise ValueError(f"key 'start_stage' = {self.start_stage} must be < the number of stages ({n})")
        if self.down_threshold >= self.up_threshold:
            raise ValueError(f"down_threshold ({self.down_threshold}) must be < up_threshold ({self.up_threshold})")


@dataclass(frozen=True)
class Stage:
    index: int
    obstacles: int
    speed: float
    boxes: int
    walls: int | None = None  # most interior walls (None: the world parameters' walls_max)


class Curriculum:
    def __init__(self, params: CurriculumParams, log: Callable[[str], None] | None = None):
        self.params = params
        self.log = log or (lambda msg: None)
        self.index = params.start_stage
        self.outcomes: deque[bool] = deque(maxlen=params.window)
        self.changes: list[dict] = []

    @property
    def n_stages(self) -> int:
        return len(self.params.stage_obstacles)

    @property
    def stage(self) -> Stage:
        p, i = self.params, self.index
        return Stage(i, p.stage_obstacles[i], p.stage_speeds[i], p.stage_boxes[i], p.stage_walls[i])

    def success_rate(self) -> float:
        return sum(self.outcomes) / len(self.outcomes) if self.outcomes else 0.0

    def record(self, success: bool, stage: int | None = None, step: int = 0) -> bool:
        """Add one finished episode (played at ``stage``; others are ignored). True if the stage changed."""
        if stage is not None and stage != self.index:
            return False
        self.outcomes.append(bool(success))
        if len(self.outcomes) < self.params.window:
            return False
        rate = self.success_rate()
        new = self.index
        if rate > self.params.up_threshold and self.index + 1 < self.n_stages:
            new = self.index + 1
        elif rate < self.params.down_threshold and self.index > 0:
            new = self.index - 1
        if new == self.index:
            return False
        change = {"step": int(step), "from": self.index, "to": new, "success_rate": round(rate, 4)}
        self.changes.append(change)
        self.index = new
        self.outcomes.clear()
        s = self.stage
        self.log(f"curriculum: stage {change['from']} -> {new} at env step {step} (rolling success {rate:.2f}); "
                 f"now {s.obstacles} obstacles at {s.speed} m/s, {s.boxes} boxes, up to {s.walls} walls")
        return True

    # -- checkpointing (plain types only) ------------------------------------------------------
    def state_dict(self) -> dict:
        return {"index": self.index, "outcomes": [bool(x) for x in self.outcomes], "changes": list(self.changes)}

    def load_state_dict(self, state: dict) -> None:
        self.index = int(state["index"])
        self.outcomes = deque((bool(x) for x in state["outcomes"]), maxlen=self.params.window)
        self.changes = [dict(c) for c in state["changes"]]
