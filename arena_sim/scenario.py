"""Scenarios: robot start and goal plus groups of dynamic obstacles, loaded from YAML.

YAML keys (all positions in metres, ``map`` frame)::

    name: office_obstacles_10
    description: free text (optional)
    start: random | [x, y, theta]
    goal: random | [x, y]
    min_path_distance: 10.0        # m along the path, for random start/goal
    obstacles:
      - count: 5
        radius: [0.2, 0.3]         # or one number; drawn uniformly per obstacle and episode
        speed: 0.3                 # m/s
        motion: random | waypoints
        waypoints: [[x, y], ...]   # waypoints only
        mode: yoyo | loop          # waypoints only
        trigger: {position: [x, y] | robot_start | obstacle, range: 3.0}
        jitter: 0.5                # m: the route is shifted by a random offset per episode
        phase: random              # or a number in [0, 1): where on its route the group starts

``count`` obstacles of a waypoint group are spread evenly along their route, the first at
``phase`` (a share of the route's cycle; 0 by default, its first waypoint; ``random``: drawn
per episode, so slow obstacles do not always start far from the robot's way). A trigger
holds the obstacles still until the robot comes within ``range`` of the trigger point:
``robot_start`` is the episode's start, ``obstacle`` (an extension) each obstacle's own
position. Loading checks the scenario against its map: unknown keys, impossible values,
more obstacles than the free space can hold, start, goal or waypoints inside walls and a
goal unreachable from the start all raise a one-line ``ScenarioError`` naming file and key.
A fixed start inside the robot's inflation is snapped to the nearest free cell.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arena_sim.errors import ArenaError, ScenarioError
from arena_sim.obstacles import segment_clear
from arena_sim.params import read_yaml
from arena_sim.types import RobotParams
from arena_sim.world import World

SCENARIO_KEYS = ("name", "description", "start", "goal", "min_path_distance", "obstacles")
GROUP_KEYS = ("count", "radius", "speed", "motion", "waypoints", "mode", "trigger", "jitter", "phase")
TRIGGER_KEYS = ("position", "range")
DEFAULT_RADIUS = (0.2, 0.3)
DEFAULT_SPEED = 0.3
DEFAULT_MIN_PATH = 10.0
MAX_RADIUS = 2.0
MAX_SPEED = 5.0
# Obstacles may cover at most this share of the free space their centres can reach.
MAX_FILL = 0.25


@dataclass(frozen=True)
class Trigger:
    position: tuple[float, float] | str  # (x, y), "robot_start" or "obstacle"
    range: float  # m


@dataclass(frozen=True)
class ObstacleGroup:
    count: int
    radius: tuple[float, float] = DEFAULT_RADIUS  # (lo, hi) m
    speed: float = DEFAULT_SPEED  # m/s
    motion: str = "random"  # random | waypoints
    waypoints: tuple[tuple[float, float], ...] = ()
    mode: str = "yoyo"  # yoyo | loop
    trigger: Trigger | None = None
    jitter: float = 0.0  # m
    phase: float | str = 0.0  # share of the route's cycle where the first obstacle starts, or "random"


@dataclass(frozen=True)
class Scenario:
    name: str
    start: str | tuple[float, float, float]  # "random" or (x, y, theta)
    goal: str | tuple[float, float]  # "random" or (x, y)
    min_path_distance: float = DEFAULT_MIN_PATH  # m, geodesic, for random start/goal
    obstacles: tuple[ObstacleGroup, ...] = ()
    source: str = ""
    description: str = ""

    @property
    def n_obstacles(self) -> int:
        return sum(g.count for g in self.obstacles)

    # --- construction ------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path, world: World, robot: RobotParams | None = None) -> "Scenario":
        """Load and validate a scenario file against ``world`` (ScenarioError on bad input)."""
        robot = robot or RobotParams.load()
        try:
            data = read_yaml(path, "scenario file")
        except ArenaError as e:
            raise ScenarioError(str(e)) from None
        sc = parse(data, str(path))
        return sc.validated(world, robot)

    @classmethod
    def random(cls, world: World, obstacles: int, speed: float = DEFAULT_SPEED,
               robot: RobotParams | None = None, min_path_distance: float = DEFAULT_MIN_PATH) -> "Scenario":
        """Random start and goal at least ``min_path_distance`` apart along the path,
        ``obstacles`` random-motion obstacles at ``speed`` m/s."""
        groups = (ObstacleGroup(count=int(obstacles), speed=float(speed)),) if obstacles else ()
        # Errors name what the user gave (issue 17: "<random>" read as a file name).
        source = (f"--obstacles {obstacles} on map '{world.name}' (a random scenario: the map has no "
                  f"scenarios/obstacles_{obstacles}.yaml)")
        sc = cls(name=f"random_{int(obstacles)}", start="random", goal="random",
                 min_path_distance=float(min_path_distance), obstacles=groups, source=source)
        _check_group_values(sc, source)
        return sc.validated(world, robot or RobotParams.load())

    def with_overrides(self, obstacles: int | None = None, speed: float | None = None) -> "Scenario":
        """A copy with every group's speed set to ``speed`` and the total obstacle count set
        to ``obstacles``: groups are cut from the last one, or a random-motion group with
        the missing number is appended."""
        groups = list(self.obstacles)
        if speed is not None:
            if not (_is_num(speed) and 0.0 <= speed <= MAX_SPEED):
                raise ScenarioError(f"{self.source or self.name}: speed override {speed!r} must be in [0, {MAX_SPEED}]")
            groups = [dataclasses.replace(g, speed=float(speed)) for g in groups]
        if obstacles is not None:
            if not (isinstance(obstacles, int) and not isinstance(obstacles, bool) and obstacles >= 0):
                raise ScenarioError(f"{self.source or self.name}: obstacles override {obstacles!r} must be an integer >= 0")
            total = sum(g.count for g in groups)
            if obstacles < total:
                cut, left = [], obstacles
                for g in groups:
                    if left > 0:
                        cut.append(dataclasses.replace(g, count=min(g.count, left)))
                        left -= min(g.count, left)
                groups = cut
            elif obstacles > total:
                sp = speed if speed is not None else (groups[0].speed if groups else DEFAULT_SPEED)
                groups.append(ObstacleGroup(count=obstacles - total, speed=float(sp)))
        return dataclasses.replace(self, obstacles=tuple(groups))

    # --- checks against the map ----------------------------------------------------------
    def validated(self, world: World, robot: RobotParams) -> "Scenario":
        """Check against ``world``; returns a copy with a fixed start snapped out of the inflation."""
        src = self.source or self.name
        from arena_sim.episodes import robot_free_mask  # cached per world

        free = robot_free_mask(world, robot.radius)
        if not free.any():
            raise ScenarioError(f"{src}: the map '{world.name}' has no free space for a robot of radius {robot.radius} m")
        start = self.start
        if start != "random":
            xy = np.asarray(start[:2], dtype=float)
            if _in_wall(world, xy):
                raise ScenarioError(f"{src}: key 'start' = {list(start)} lies inside a wall or outside the map")
            if not _at(free, world, xy):
                snapped = world.nearest_free(xy, free)
                start = (float(snapped[0]), float(snapped[1]), float(start[2]))
        if self.goal != "random":
            gxy = np.asarray(self.goal, dtype=float)
            if _in_wall(world, gxy):
                raise ScenarioError(f"{src}: key 'goal' = {list(self.goal)} lies inside a wall or outside the map")
            if start != "random":
                from arena_sim.episodes import robot_free_labels

                labels = robot_free_labels(world, robot.radius)
                ls = labels[tuple(world.world_to_cell(np.asarray(start[:2]))[::-1])]
                lg = labels[tuple(world.world_to_cell(world.nearest_free(gxy, free))[::-1])]
                if ls != lg:
                    raise ScenarioError(f"{src}: key 'goal' = {list(self.goal)} cannot be reached from the start {list(start[:2])}")
        for gi, g in enumerate(self.obstacles):
            key = f"obstacles[{gi}]"
            r = g.radius[1]
            for wi, p in enumerate(g.waypoints):
                if float(world.clearance(np.asarray(p))) < r + world.resolution:
                    raise ScenarioError(f"{src}: {key}.waypoints[{wi}] = {list(p)} is closer than the obstacle "
                                        f"radius {r} m to a wall (or outside the map)")
            wps = list(g.waypoints) + ([g.waypoints[0]] if g.mode == "loop" and len(g.waypoints) > 2 else [])
            for wi in range(len(wps) - 1):
                if not segment_clear(world.distance, world.origin[0], world.origin[1], world.resolution,
                                     wps[wi][0], wps[wi][1], wps[wi + 1][0], wps[wi + 1][1], r):
                    raise ScenarioError(f"{src}: {key}.waypoints: the segment {list(wps[wi])} -> {list(wps[wi + 1])} "
                                        f"passes through a wall for an obstacle of radius {r} m")
            if g.motion == "random" and g.count > 0 and not (world.distance >= r + world.resolution).any():
                raise ScenarioError(f"{src}: {key}: no free space for obstacles of radius {r} m")
        # Capacity: total obstacle disc area against the free area their centres can use.
        if self.obstacles:
            r_max = max(g.radius[1] for g in self.obstacles)
            free_area = float((world.distance >= r_max).sum()) * world.resolution ** 2
            need = sum(g.count * math.pi * g.radius[1] ** 2 for g in self.obstacles)
            if need > MAX_FILL * free_area:
                raise ScenarioError(f"{src}: key 'obstacles': {self.n_obstacles} obstacles need {need:.1f} m^2 but the "
                                    f"free space of map '{world.name}' holds at most {MAX_FILL * free_area:.1f} m^2 "
                                    f"of obstacles ({int(MAX_FILL * 100)}% of {free_area:.1f} m^2)")
        return dataclasses.replace(self, start=start)


# --- parsing -------------------------------------------------------------------------------
def parse(data, source: str) -> Scenario:
    """Scenario from a parsed YAML mapping; checks keys, types and ranges (not the map)."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: expected a mapping with keys {', '.join(SCENARIO_KEYS)}")
    _unknown(data, SCENARIO_KEYS, source, "")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"{source}: key 'name' = {name!r} must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(f"{source}: key 'description' must be a string")
    start = data.get("start", "random")
    if start != "random":
        if not (isinstance(start, list) and len(start) == 3 and all(_is_num(v) and math.isfinite(v) for v in start)):
            raise ScenarioError(f"{source}: key 'start' = {start!r} must be 'random' or [x, y, theta]")
        start = tuple(float(v) for v in start)
    goal = data.get("goal", "random")
    if goal != "random":
        if not (isinstance(goal, list) and len(goal) == 2 and all(_is_num(v) and math.isfinite(v) for v in goal)):
            raise ScenarioError(f"{source}: key 'goal' = {goal!r} must be 'random' or [x, y]")
        goal = tuple(float(v) for v in goal)
    mpd = data.get("min_path_distance", DEFAULT_MIN_PATH)
    if not (_is_num(mpd) and 0.0 <= mpd < 1e4):
        raise ScenarioError(f"{source}: key 'min_path_distance' = {mpd!r} must be a number >= 0 (m)")
    raw = data.get("obstacles", [])
    if raw is None:
        raw = []
    if not isinstance(raw, list):
        raise ScenarioError(f"{source}: key 'obstacles' must be a list of obstacle groups")
    groups = tuple(_parse_group(g, source, f"obstacles[{i}]") for i, g in enumerate(raw))
    sc = Scenario(name=name, start=start, goal=goal, min_path_distance=float(mpd), obstacles=groups,
                  source=source, description=description)
    _check_group_values(sc, source)
    return sc


def _parse_group(g, source: str, key: str) -> ObstacleGroup:
    if not isinstance(g, dict):
        raise ScenarioError(f"{source}: {key} must be a mapping with keys {', '.join(GROUP_KEYS)}")
    _unknown(g, GROUP_KEYS, source, key + ".")
    if "count" not in g:
        raise ScenarioError(f"{source}: {key}: missing required key 'count'")
    count = g["count"]
    if not (isinstance(count, int) and not isinstance(count, bool) and 0 <= count <= 10000):
        raise ScenarioError(f"{source}: {key}.count = {count!r} must be an integer in [0, 10000]")
    radius = g.get("radius", list(DEFAULT_RADIUS))
    if _is_num(radius):
        radius = [radius, radius]
    if not (isinstance(radius, list) and len(radius) == 2 and all(_is_num(v) for v in radius)
            and 0.0 < radius[0] <= radius[1] <= MAX_RADIUS):
        raise ScenarioError(f"{source}: {key}.radius = {radius!r} must be a number or [lo, hi] "
                            f"with 0 < lo <= hi <= {MAX_RADIUS} (m)")
    speed = g.get("speed", DEFAULT_SPEED)
    if not (_is_num(speed) and 0.0 <= speed <= MAX_SPEED):
        raise ScenarioError(f"{source}: {key}.speed = {speed!r} must be a number in [0, {MAX_SPEED}] (m/s)")
    motion = g.get("motion", "random")
    if motion not in ("random", "waypoints"):
        raise ScenarioError(f"{source}: {key}.motion = {motion!r} must be one of random, waypoints")
    waypoints = g.get("waypoints")
    mode = g.get("mode", "yoyo")
    if motion == "waypoints":
        if not (isinstance(waypoints, list) and waypoints and all(
                isinstance(p, list) and len(p) == 2 and all(_is_num(v) and math.isfinite(v) for v in p)
                for p in waypoints)):
            raise ScenarioError(f"{source}: {key}.waypoints = {waypoints!r} must be a non-empty list of [x, y]")
        if mode not in ("yoyo", "loop"):
            raise ScenarioError(f"{source}: {key}.mode = {mode!r} must be one of yoyo, loop")
        wps = tuple((float(p[0]), float(p[1])) for p in waypoints)
    else:
        for k in ("waypoints", "mode", "phase"):
            if k in g:
                raise ScenarioError(f"{source}: {key}.{k} is only allowed with motion: waypoints")
        wps = ()
    trigger = None
    if g.get("trigger") is not None:
        t = g["trigger"]
        if not isinstance(t, dict):
            raise ScenarioError(f"{source}: {key}.trigger must be a mapping with keys position, range")
        _unknown(t, TRIGGER_KEYS, source, key + ".trigger.")
        pos = t.get("position", "obstacle")
        if pos not in ("robot_start", "obstacle"):
            if not (isinstance(pos, list) and len(pos) == 2 and all(_is_num(v) and math.isfinite(v) for v in pos)):
                raise ScenarioError(f"{source}: {key}.trigger.position = {pos!r} must be [x, y], robot_start or obstacle")
            pos = (float(pos[0]), float(pos[1]))
        rng = t.get("range")
        if not (_is_num(rng) and rng > 0.0):
            raise ScenarioError(f"{source}: {key}.trigger.range = {rng!r} must be a number > 0 (m)")
        trigger = Trigger(position=pos, range=float(rng))
    jitter = g.get("jitter", 0.0)
    if not (_is_num(jitter) and 0.0 <= jitter <= 100.0):
        raise ScenarioError(f"{source}: {key}.jitter = {jitter!r} must be a number in [0, 100] (m)")
    phase = g.get("phase", 0.0)
    if not (phase == "random" or (_is_num(phase) and 0.0 <= phase < 1.0)):
        raise ScenarioError(f"{source}: {key}.phase = {phase!r} must be random or a number in [0, 1)")
    return ObstacleGroup(count=count, radius=(float(radius[0]), float(radius[1])), speed=float(speed),
                         motion=motion, waypoints=wps, mode=mode if motion == "waypoints" else "yoyo",
                         trigger=trigger, jitter=float(jitter), phase=phase if phase == "random" else float(phase))


def _check_group_values(sc: Scenario, source: str) -> None:
    if sc.n_obstacles > 10000:
        raise ScenarioError(f"{source}: key 'obstacles': {sc.n_obstacles} obstacles, at most 10000 allowed")


def _unknown(d: dict, allowed, source: str, prefix: str) -> None:
    bad = sorted(str(k) for k in d if k not in allowed)
    if bad:
        raise ScenarioError(f"{source}: unknown key '{prefix}{bad[0]}' (allowed: {', '.join(allowed)})")


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _in_wall(world: World, xy: np.ndarray) -> bool:
    cell = world.world_to_cell(xy)
    if not world.in_bounds(cell):
        return True
    return bool(world.occupied[cell[1], cell[0]])


def _at(mask: np.ndarray, world: World, xy: np.ndarray) -> bool:
    cell = world.world_to_cell(xy)
    return bool(world.in_bounds(cell) and mask[cell[1], cell[0]])


# --- choosing a scenario for a run -----------------------------------------------------------
DEFAULT_CELL = (10, 0.2)  # (obstacles, speed m/s) of a run given neither a scenario nor a count/speed


def default_cell(scenario, obstacles: int | None, speed: float | None) -> tuple[int | None, float | None]:
    """The (obstacles, speed) a run uses: without a scenario file, the grid's middle cell
    (``DEFAULT_CELL``) for what is not given; with one, what is given (None: the scenario's).
    The headless runner, the launcher and the simulator node all start from this rule."""
    if scenario:
        return obstacles, speed
    return (DEFAULT_CELL[0] if obstacles is None else obstacles, DEFAULT_CELL[1] if speed is None else speed)


def scenario_dir(world: World) -> Path:
    """Where a map's scenarios live: ``<map folder>/scenarios``."""
    return Path(world.source).parent / "scenarios" if world.source else Path(".")


def resolve_scenario(map_name_or_path, scenario=None, obstacles: int | None = None, speed: float | None = None,
                     robot: RobotParams | None = None) -> tuple[World, Scenario]:
    """The (World, Scenario) for a run.

    An explicit scenario file wins; else the map's shipped ``scenarios/obstacles_<N>.yaml``
    when it exists; else a random scenario (random start and goal >= 10 m apart along the
    path, ``obstacles`` random-motion obstacles). ``speed`` and ``obstacles``, when given,
    override the scenario's (see ``Scenario.with_overrides``).
    """
    robot = robot or RobotParams.load()
    world = World.from_name_or_path(map_name_or_path)
    if scenario is not None:
        path = Path(scenario)
        if not path.is_file() and (scenario_dir(world) / path).is_file():
            path = scenario_dir(world) / path
        elif not path.is_file() and (scenario_dir(world) / f"{scenario}.yaml").is_file():
            path = scenario_dir(world) / f"{scenario}.yaml"
        sc = Scenario.load(path, world, robot)
        if obstacles is not None or speed is not None:
            sc = sc.with_overrides(obstacles=obstacles, speed=speed).validated(world, robot)
        return world, sc
    n = 0 if obstacles is None else obstacles
    shipped = scenario_dir(world) / f"obstacles_{n}.yaml"
    if obstacles is not None and shipped.is_file():
        sc = Scenario.load(shipped, world, robot)
        if speed is not None:
            sc = sc.with_overrides(speed=speed)
        return world, sc
    return world, Scenario.random(world, n, DEFAULT_SPEED if speed is None else speed, robot)
