"""One cell of an evaluation (planner x map x obstacles x speed): build its cores, run episodes.

Both headless runners (``arena_eval.run``, ``arena_eval.suite``) go through ``CellRunner``:
the same parameter files as the ROS nodes (params/robot.yaml, simulator.yaml,
global_planner.yaml, waypoint.yaml, <planner>.yaml), the same scenario resolution, the same
episode seeds (arena_sim.seeds). An episode's result depends only on its seed, not on the
episodes run before it in the same process, so resumed and parallel runs give the same rows.
"""
from __future__ import annotations

from dataclasses import dataclass

from arena_eval.episode import WIRES, run_episode
from arena_eval.metrics import EpisodeCollector, EpisodeRecord
from arena_eval.results import CellKey
from arena_sim.errors import ConfigError
from arena_sim.params import PARAMS_DIR, load_params
from arena_sim.seeds import episode_seed
from arena_sim.types import RobotParams

WAYPOINT_MODES = ("spatial_horizon", "subsample")


@dataclass(frozen=True)
class CellSpec:
    """What one cell runs. ``cell_index`` is the scenario's position in the suite grid
    (maps x obstacles x speeds; planners share it, so they meet the same episodes)."""

    planner: str
    map: str  # shipped map name or map_server YAML path
    obstacles: int | None  # None: the scenario file's count
    speed: float | None  # obstacle speed, m/s; None: the scenario file's
    seed: int  # suite seed
    cell_index: int = 0
    scenario: str | None = None  # explicit scenario YAML (wins over obstacles/speed's shipped one)
    waypoint_mode: str | None = None  # None: as in params/waypoint.yaml
    wire: str = "bytes"  # the round trips, one of arena_eval.episode.WIRES
    planner_params: tuple[tuple[str, object], ...] = ()  # overrides of params/<planner>.yaml, e.g. model_path
    global_planner_params: tuple[tuple[str, object], ...] = ()  # overrides of params/global_planner.yaml
    waypoint_params: tuple[tuple[str, object], ...] = ()  # overrides of params/waypoint.yaml

    @property
    def key(self) -> CellKey:
        """The results key; needs obstacles and speed set (see ``CellRunner.key`` otherwise)."""
        return CellKey(self.planner, self.map, int(self.obstacles), float(self.speed), int(self.seed))


class CellRunner:
    """The cores of one cell, built once and reset per episode.

    Raises ``ArenaError`` (one line) for an unknown map or planner, a bad scenario or a bad
    parameter file.
    """

    def __init__(self, spec: CellSpec):
        from arena_planners.astar import AStarParams, AStarPlanner
        from arena_planners.base import make_planner
        from arena_sim.scenario import resolve_scenario
        from arena_sim.simulation import SimParams, Simulation
        from arena_waypoint.waypoint import WaypointGenerator, WaypointParams

        if spec.wire not in WIRES:
            raise ConfigError(f"wire '{spec.wire}' must be one of {', '.join(WIRES)}")
        self.spec = spec
        robot = RobotParams.load()
        # The planner first: an unknown name fails before the (slower) map and scenario load.
        self.local_planner = make_planner(spec.planner, robot, overrides=dict(spec.planner_params) or None)
        self.world, self.scenario = resolve_scenario(spec.map, scenario=spec.scenario,
                                                     obstacles=spec.obstacles, speed=spec.speed)
        # With a scenario file and no overrides, report what the scenario holds.
        speeds = [g.speed for g in self.scenario.obstacles]
        self.key = CellKey(spec.planner, spec.map,
                           int(spec.obstacles) if spec.obstacles is not None else self.scenario.n_obstacles,
                           float(spec.speed) if spec.speed is not None else float(max(speeds, default=0.0)),
                           int(spec.seed))
        sim_params = load_params(SimParams, PARAMS_DIR / "simulator.yaml", "simulator")
        self.sim = Simulation(self.world, self.scenario, robot, sim_params)
        overrides = dict(spec.waypoint_params)
        if spec.waypoint_mode:
            if overrides.get("mode", spec.waypoint_mode) != spec.waypoint_mode:
                raise ConfigError(f"waypoint mode given twice: '{spec.waypoint_mode}' and '{overrides['mode']}'")
            overrides["mode"] = spec.waypoint_mode
        self.waypoint = WaypointGenerator(load_params(WaypointParams, PARAMS_DIR / "waypoint.yaml",
                                                      "waypoint_generator", overrides or None))
        # The global planner node plans on /map as decoded (float32 resolution on the wire).
        if spec.wire != "none":
            from arena_sim import codec
            self.planner_world = codec.roundtrip_world(self.world)
        else:
            self.planner_world = self.world
        self.global_planner = AStarPlanner(robot, load_params(AStarParams, PARAMS_DIR / "global_planner.yaml",
                                                               "global_planner", dict(spec.global_planner_params) or None))

    def run(self, episode: int, recording=None) -> EpisodeRecord:
        """Run episode ``episode`` of this cell and return its record (``recording``: an
        ``arena_eval.recording.HeadlessRecording`` that gets its messages)."""
        seed = episode_seed(self.spec.seed, self.spec.cell_index, episode)
        tap = recording.tap(episode, self.sim.stamp) if recording is not None else None
        events = run_episode(self.sim, self.waypoint, self.global_planner, self.local_planner, seed, episode,
                             wire=self.spec.wire, world=self.planner_world, tap=tap)
        if recording is not None:
            recording.episode_done(episode)
        collector = EpisodeCollector()
        records = list(collector.consume(events))
        if collector.errors or len(records) != 1:
            # Our own simulator broke the event contract: a bug, not bad user input.
            raise RuntimeError(f"episode {episode} of {self.key.slug}: {collector.errors} malformed "
                               f"events, {len(records)} episode_end events")
        return records[0]


# --- worker processes (arena_eval.suite --jobs N) ---------------------------------------
_cached: tuple[CellSpec, CellRunner] | None = None


def run_one(task: tuple[CellSpec, int]) -> tuple[CellKey, EpisodeRecord]:
    """Run one episode in a worker process, reusing the last cell's cores (tasks come cell by cell)."""
    global _cached
    spec, episode = task
    if _cached is None or _cached[0] != spec:
        _cached = None  # free the old cell before building the new one
        _cached = (spec, CellRunner(spec))
    return _cached[1].key, _cached[1].run(episode)
