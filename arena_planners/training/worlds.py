"""Random training worlds (the paper: walls and static obstacles spawned randomly each episode).

A world is a walled square of ``size`` metres at ``resolution`` m/cell (every world of a batch has
the same grid shape) with a random number of interior walls and static boxes:
- walls are axis-aligned, ``wall_thickness`` thick, start from the border or float freely, and
  with probability ``door_probability`` have a doorway cut into them, so the worlds hold rooms,
  corridors and doors like the office map without being it;
- boxes are axis-aligned rectangles (desks, cabinets).
With probability ``corridor_probability`` a world is instead a corridor world: a corridor across
the whole world with rooms on both sides, each room with one door onto it (the layout of an office
floor, drawn at random). The evaluation maps (office, empty) are never used for training. Dynamic
obstacles are added by the environment (arena_planners/training/env.py), not here.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arena_sim.params import param
from arena_sim.world import World


@dataclass(frozen=True)
class WorldParams:
    size: float = param(12.0, 3.0, 100.0, help="side of the square training world [m]")
    resolution: float = param(0.05, 0.01, 1.0, help="grid resolution [m/cell] (the evaluation maps use 0.05)")
    border: float = param(0.15, 0.0, 2.0, help="thickness of the outer wall [m]")
    walls_min: int = param(0, 0, 100, help="fewest interior walls per world")
    walls_max: int = param(5, 0, 100, help="most interior walls per world")
    wall_length: tuple[float, float] = param((2.0, 7.0), 0.1, 100.0, help="interior wall length range [m]")
    wall_thickness: float = param(0.15, 0.05, 2.0, help="interior wall thickness [m]")
    door_probability: float = param(0.6, 0.0, 1.0, help="chance that a wall has a doorway")
    door_width: tuple[float, float] = param((1.2, 2.0), 0.1, 100.0, help="doorway width range [m]")
    box_size: tuple[float, float] = param((0.3, 1.2), 0.05, 100.0, help="static box side range [m]")
    corridor_probability: float = param(0.0, 0.0, 1.0, help="chance that a world is a corridor with rooms "
                                        "on both sides instead of random walls")
    corridor_width: tuple[float, float] = param((2.0, 3.2), 0.8, 100.0, help="corridor width range [m]")

    def __post_init__(self):
        for name in ("wall_length", "door_width", "box_size", "corridor_width"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"key '{name}' = [{lo}, {hi}] must be [low, high] with low <= high")
        if self.walls_min > self.walls_max:
            raise ValueError(f"walls_min ({self.walls_min}) must be <= walls_max ({self.walls_max})")
        if self.corridor_probability > 0 and self.corridor_width[1] + 2 * (self.wall_thickness + 1.5) > self.size:
            raise ValueError(f"corridor_width up to {self.corridor_width[1]} m leaves no rooms in a world of "
                             f"size {self.size} m (need 1.5 m deep rooms on both sides)")


@dataclass(frozen=True)
class Corridor:
    """Where a corridor world's corridor lies: its centre line (y = centre, or x = centre when
    ``vertical``) and its free width [m]."""
    centre: float
    width: float
    vertical: bool


class _Grid:
    """A square occupancy grid drawn in metres (x right, y up, origin at the corner)."""

    def __init__(self, p: WorldParams):
        self.p, self.n = p, int(round(p.size / p.resolution))
        self.occ = np.zeros((self.n, self.n), dtype=bool)
        if p.border > 0:
            size = p.size
            for box in ((0, 0, size, p.border), (0, size - p.border, size, size),
                        (0, 0, p.border, size), (size - p.border, 0, size, size)):
                self.mark(*box)

    def mark(self, x0: float, y0: float, x1: float, y1: float, value: bool = True) -> None:
        res, n = self.p.resolution, self.n
        i0, i1 = sorted((int(round(x0 / res)), int(round(x1 / res))))
        j0, j1 = sorted((int(round(y0 / res)), int(round(y1 / res))))
        self.occ[max(j0, 0):min(max(j1, j0 + 1), n), max(i0, 0):min(max(i1, i0 + 1), n)] = value

    def world(self, name: str, transpose: bool = False) -> World:
        occ = self.occ.T.copy() if transpose else self.occ
        return World(occupied=occ, resolution=self.p.resolution, origin=(0.0, 0.0), name=name, source=f"<{name}>")


def random_world(p: WorldParams, rng: np.random.Generator, boxes: int = 0, walls_max: int | None = None,
                 name: str = "training") -> World:
    """Draw one world; ``walls_max`` (e.g. from the curriculum stage) caps the interior walls."""
    grid = _Grid(p)
    mark = grid.mark
    size, t = p.size, p.wall_thickness
    hi = p.walls_max if walls_max is None else min(p.walls_max, int(walls_max))
    n_walls = int(rng.integers(min(p.walls_min, hi), hi + 1))
    for _ in range(n_walls):
        length = rng.uniform(*p.wall_length)
        across = rng.uniform(1.5, size - 1.5)  # keep a robot-wide gap to parallel border walls
        if rng.random() < 0.5:  # from a border wall, like a room divider
            a0 = 0.0 if rng.random() < 0.5 else size - length
        else:
            a0 = rng.uniform(0.0, max(size - length, 0.0))
        a1 = min(a0 + length, size)
        horizontal = rng.random() < 0.5
        seg = (a0, across - t / 2, a1, across + t / 2)
        mark(*(seg if horizontal else (seg[1], seg[0], seg[3], seg[2])))
        if rng.random() < p.door_probability and a1 - a0 > p.door_width[0] + 0.5:
            w = min(rng.uniform(*p.door_width), a1 - a0 - 0.5)
            d0 = rng.uniform(a0 + 0.25, max(a0 + 0.25, a1 - 0.25 - w))
            gap = (d0, across - t, d0 + w, across + t)
            mark(*(gap if horizontal else (gap[1], gap[0], gap[3], gap[2])), value=False)
    for _ in range(int(boxes)):
        w, h = rng.uniform(*p.box_size, size=2)
        x, y = rng.uniform(p.border, size - p.border - max(w, h), size=2)
        mark(x, y, x + w, y + h)
    return grid.world(name)


def corridor_world(p: WorldParams, rng: np.random.Generator, boxes: int = 0,
                   name: str = "training") -> tuple[World, Corridor]:
    """A corridor across the world, ``corridor_width`` wide, with two or three rooms on each side
    (dividers run from the corridor wall to the border) and a door from every room onto the
    corridor; ``boxes`` static boxes stand in the rooms. Horizontal or vertical at
    random (a vertical one is the horizontal grid transposed)."""
    grid = _Grid(p)
    size, t, b = p.size, p.wall_thickness, p.border
    width = rng.uniform(*p.corridor_width)
    centre = rng.uniform(b + t + 1.5 + width / 2, size - b - t - 1.5 - width / 2)
    walls = ((b, centre - width / 2 - t, centre - width / 2), (size - b, centre + width / 2, centre + width / 2 + t))
    for edge, y0, y1 in walls:  # edge: the border the rooms of this side reach
        grid.mark(0, y0, size, y1)
        # Dividers without doorways: a room is left only through its door onto the corridor.
        dividers = np.sort(rng.uniform(2.5, size - 2.5, size=int(rng.integers(1, 3))))
        dividers = [x for k, x in enumerate(dividers) if k == 0 or x - dividers[k - 1] > 2.0]
        for x in dividers:
            grid.mark(x - t / 2, edge, x + t / 2, y0 if edge > centre else y1)
        for a0, a1 in zip([0.0, *dividers], [*dividers, size]):  # one door per room onto the corridor
            w = min(rng.uniform(*p.door_width), a1 - a0 - 0.6)
            d0 = rng.uniform(a0 + 0.3, max(a0 + 0.3, a1 - 0.3 - w))
            grid.mark(d0, y0 - t / 2, d0 + w, y1 + t / 2, value=False)
    band = (centre - width / 2 - t - 0.2, centre + width / 2 + t + 0.2)  # keep the corridor free of boxes
    for _ in range(int(boxes)):
        w, h = rng.uniform(*p.box_size, size=2)
        for _try in range(10):
            x, y = rng.uniform(b, size - b - max(w, h), size=2)
            if y + h < band[0] or y > band[1]:
                grid.mark(x, y, x + w, y + h)
                break
    vertical = bool(rng.random() < 0.5)
    return grid.world(name, transpose=vertical), Corridor(centre=float(centre), width=float(width), vertical=vertical)
