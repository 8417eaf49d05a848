"""Drawing one training episode: a random world (or the current one again), start, goal and the
dynamic obstacles' groups, from the episode's seed and the curriculum stage.

An episode depends on nothing but (seed, stage, the world it may reuse); ``EpisodeDrawer`` holds
only parameters (arena_planners.training.env keeps the worlds' state).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arena_planners.training.curriculum import Stage
from arena_planners.training.worlds import Corridor, WorldParams, corridor_world, random_world
from arena_sim.episodes import largest_component_cells
from arena_sim.errors import ArenaError
from arena_sim.obstacles import route_clear
from arena_sim.scenario import ObstacleGroup
from arena_sim.seeds import child
from arena_sim.world import World


@dataclass(frozen=True)
class EpisodeDraw:
    """One drawn episode. ``fresh``: the world was drawn for it (else the given one is reused)."""

    world: World
    corridor: Corridor | None
    start: np.ndarray  # (x, y, theta)
    goal: np.ndarray  # (x, y)
    groups: tuple  # ObstacleGroup, ...
    fresh: bool


class EpisodeDrawer:
    """Training episodes from ``env`` (EnvParams) and ``world_params``, for a robot of ``robot_radius``."""

    def __init__(self, env, world_params: WorldParams, robot_radius: float):
        self.env, self.world_params, self.robot_radius = env, world_params, float(robot_radius)

    def draw(self, ss: np.random.SeedSequence, stage: Stage, reuse=None) -> EpisodeDraw:
        """The episode of seed ``ss`` at ``stage``; ``reuse`` = (world, corridor) plays it on that
        world (a new one is drawn if it has no start-goal pair at the set distance)."""
        rng = np.random.default_rng(child(ss, 0))
        current, fresh = reuse, False
        for _attempt in range(20):
            if current is None:
                corridor = None
                p_corridor = self.world_params.corridor_probability
                if p_corridor > 0 and rng.random() < p_corridor:  # no draw at 0: old runs stay reproducible
                    world, corridor = corridor_world(self.world_params, rng, boxes=stage.boxes)
                else:
                    world = random_world(self.world_params, rng, boxes=stage.boxes, walls_max=stage.walls)
                if largest_component_cells(world, self.robot_radius).size < 2:
                    continue
                current, fresh = (world, corridor), True
            world, corridor = current
            free = largest_component_cells(world, self.robot_radius)  # cached per world
            if corridor is None:
                start, goal = self.start_goal(world, free, rng)
            else:
                start, goal = self.room_to_room(world, free, corridor, rng)
            if start is not None:
                break
            current = None  # no pair at that distance in this world: draw another
        else:
            raise ArenaError("could not draw a training world with a start and goal "
                             f"{self.env.goal_distance_min}-{self.env.goal_distance_max} m apart "
                             "(check env/worlds parameters)")
        groups = ()
        count = stage.obstacles
        if count > 0 and self.env.sparse_fraction > 0 and rng.random() < self.env.sparse_fraction:
            count = int(rng.integers(0, count + 1))  # no draw at 0: old runs stay reproducible
        if count > 0:
            n_lanes = int(round(count * self.env.lane_fraction))
            if corridor is None:
                lanes = self.lanes(world, start, goal, n_lanes, stage.speed, rng)
            else:
                lanes = self.corridor_lanes(corridor, n_lanes, stage.speed, rng)
            wander = count - sum(g.count for g in lanes)
            groups = tuple(lanes) + ((ObstacleGroup(count=wander, radius=tuple(self.env.obstacle_radius),
                                                    speed=stage.speed),) if wander else ())
        return EpisodeDraw(world, corridor, start, goal, groups, fresh)

    def lanes(self, world, start, goal, n: int, speed: float, rng: np.random.Generator) -> list[ObstacleGroup]:
        """Up to ``n`` one-obstacle groups going back and forth (yoyo) on straight lanes.

        Each lane passes through a random point of the start-goal segment, along it (head-on and
        overtaking traffic, as in a corridor) or across it at a random angle; the obstacle starts
        at one end, at a random distance from where the robot will meet it. A lane that would
        touch a wall, or start within 1 m of the robot, is drawn again, shorter, up to 8 times; then
        that obstacle wanders instead.
        """
        start_xy, goal_xy = np.asarray(start[:2], dtype=float), np.asarray(goal, dtype=float)
        axis = np.arctan2(*(goal_xy - start_xy)[::-1])
        lo, hi = self.env.obstacle_radius
        lanes = []
        for _ in range(n):
            for attempt in range(8):  # shorter lanes fit between walls more often
                meet = start_xy + rng.uniform(0.2, 0.9) * (goal_xy - start_xy)
                heading = axis if rng.random() < 0.5 else axis + rng.uniform(np.pi / 4, 3 * np.pi / 4)
                u = np.array([np.cos(heading), np.sin(heading)])
                length = rng.uniform(*self.env.lane_length) * (1.0 - attempt / 10.0)
                before = rng.uniform(0.0, length)
                route = np.stack([meet - before * u, meet + (length - before) * u])
                if rng.random() < 0.5:
                    route = route[::-1]
                if (np.linalg.norm(route[0] - start_xy) >= self.robot_radius + hi + 1.0
                        and route_clear(world, route, "yoyo", hi)):
                    lanes.append(ObstacleGroup(count=1, radius=(lo, hi), speed=speed, motion="waypoints",
                                               waypoints=tuple(map(tuple, route)), mode="yoyo"))
                    break
        return lanes

    def corridor_lanes(self, corridor: Corridor, n: int, speed: float, rng: np.random.Generator) -> list[ObstacleGroup]:
        """``n`` obstacles going back and forth along a corridor world's corridor on one to three
        lanes at random offsets (the office pattern: traffic the robot meets head-on or overtakes
        on its way along the corridor), each lane's obstacles spread along it."""
        if n <= 0:
            return []
        lo, hi = self.env.obstacle_radius
        size, b = self.world_params.size, self.world_params.border
        half = max(corridor.width / 2 - hi - 0.05, 0.0)  # lane offsets that keep the obstacle off the walls
        k = int(min(rng.integers(1, 4), n))
        groups = []
        for count in np.bincount(np.arange(n) % k, minlength=k):
            across = corridor.centre + rng.uniform(-half, half)
            a0, a1 = b + hi + 0.05 + rng.uniform(0.0, 1.5), size - b - hi - 0.05 - rng.uniform(0.0, 1.5)
            route = ((a0, across), (a1, across))
            if corridor.vertical:
                route = tuple((y, x) for x, y in route)
            if rng.random() < 0.5:
                route = route[::-1]
            groups.append(ObstacleGroup(count=int(count), radius=(lo, hi), speed=speed, motion="waypoints",
                                        waypoints=route, mode="yoyo"))
        return groups

    def room_to_room(self, world, free: np.ndarray, corridor: Corridor, rng: np.random.Generator):
        """Start in a room near one end of the corridor and goal in a room on the other side near
        the other end (as in the office map), so the way runs along the corridor (or (None, None)
        when such a room is not reachable)."""
        xy = world.flat_cells_to_world(free)
        along, across = (xy[:, 1], xy[:, 0]) if corridor.vertical else (xy[:, 0], xy[:, 1])
        size, off = self.world_params.size, corridor.width / 2 + self.world_params.wall_thickness + 0.3
        side = 1.0 if rng.random() < 0.5 else -1.0  # the start's side of the corridor
        rooms = [side * (across - corridor.centre) > off, -side * (across - corridor.centre) > off]
        ends = [along < size * 0.3, along > size * 0.7]
        if rng.random() < 0.5:
            ends.reverse()
        ends = [np.flatnonzero(rooms[0] & ends[0]), np.flatnonzero(rooms[1] & ends[1])]
        if ends[0].size == 0 or ends[1].size == 0:
            return None, None
        s, g = xy[rng.choice(ends[0])], xy[rng.choice(ends[1])]
        return np.array([s[0], s[1], rng.uniform(-np.pi, np.pi)]), g

    def start_goal(self, world, free: np.ndarray, rng: np.random.Generator):
        """A start (x, y, theta) and goal (x, y) in the free space, distance within the range, or (None, None)."""
        lo, hi = self.env.goal_distance_min, self.env.goal_distance_max
        xy = world.flat_cells_to_world(free[rng.integers(0, free.size, size=64)])
        d = np.linalg.norm(xy[1:] - xy[0], axis=1)
        ok = np.flatnonzero((d >= lo) & (d <= hi))
        if ok.size == 0:
            return None, None
        g = xy[1 + ok[0]]
        return np.array([xy[0, 0], xy[0, 1], rng.uniform(-np.pi, np.pi)]), g
