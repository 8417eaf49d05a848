"""Gymnasium environment of the DRL local planner: ``Arena-v0`` and its vectorised form.

Importing this module registers ``Arena-v0`` (``gymnasium.make("Arena-v0")`` for one world,
``gymnasium.make_vec("Arena-v0", num_envs=64, vectorization_mode="vector_entry_point")`` or
``ArenaVectorEnv(64, ...)`` for many worlds stepped in one call of the batched simulator).

- Observation (float32), ``env.observation``: ``scan`` (ARENA) is the 360-beam scan downsampled to
  ``scan_size`` values by the minimum over each bin (paper: 344; ``scan_size = 360`` keeps the full
  scan), ``+inf`` clipped to range_max, then the subgoal's distance [m] and angle [rad] in the
  robot frame (arena_planners.drl.observation, shared with the deployed planner); ``agents``
  (CADRL) is the subgoal, the robot's speed and radius and the dynamic obstacles within
  ``sense_range`` (arena_planners.cadrl.observation), with no lidar; its danger term then reads
  the gap to the nearest agent instead of the nearest scan hit.
- Action: normalised ``[-1, 1]^2``, scaled here to v in [0, v_max] (0.3 m/s) and w in
  [-w_max, w_max] (2.7 rad/s) from params/robot.yaml.
- Reward: the paper's terms, plus an optional time cost (arena_planners.drl.reward); each term's
  value is in ``info["reward_terms"]``.
- Episodes: a random training world (arena_planners.training.worlds: walls, doors, boxes, or with
  ``worlds.corridor_probability`` a corridor with rooms; never the evaluation maps), a random
  start and goal in its free space (in a corridor world: rooms on opposite sides at the two ends),
  dynamic obstacles with random motion, ``lane_fraction`` of them on back-and-forth lanes (along
  the corridor in a corridor world); count, speed and boxes from the curriculum stage (drawn by
  arena_planners.training.episodes).
  ``terminated`` on goal and (training) collision, ``truncated`` at the time limit.
- Subgoal: from the intermediate planner with A* global plans (as at deployment; batched in
  arena_planners.drl.subgoals), or the goal itself (``subgoal: goal``).

Seeds: ``reset(seed=s)`` makes every episode of world i come from
``SeedSequence(s).spawn_key + (i, episode)``, so a seed reproduces a whole run.
"""
from __future__ import annotations

from dataclasses import dataclass

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from arena_planners.astar import AStarParams, AStarPlanner
from arena_planners.cadrl.observation import agent_observation, nearest_clearance
from arena_planners.cadrl.observation import obs_size as cadrl_obs_size
from arena_planners.drl.observation import action_to_command, observation_vector
from arena_planners.drl.reward import RewardParams, reward_terms, total
from arena_planners.drl.subgoals import BatchedWaypoints
from arena_planners.training.curriculum import Stage
from arena_planners.training.episodes import EpisodeDrawer
from arena_planners.training.worlds import Corridor, WorldParams
from arena_sim.errors import PlanningError
from arena_sim.params import param
from arena_sim.scenario import Scenario
from arena_sim.seeds import as_seed_sequence, child
from arena_sim.simulation import GOAL, REASONS as SIM_REASONS, TIMEOUT, BatchedSimulation, SimParams
from arena_sim.types import RobotParams
from arena_waypoint.waypoint import WaypointParams

ENV_ID = "Arena-v0"
REASONS = {name: code for code, name in enumerate(SIM_REASONS)}  # running, goal, timeout, collision


@dataclass(frozen=True)
class EnvParams:
    """Training environment (params/drl_train.yaml, section ``env``)."""

    scan_size: int = param(344, 1, 4096, help="scan values in the observation (min over bins; 360 = full scan)")
    subgoal: str = param("waypoint", choices=("waypoint", "goal"),
                         help="waypoint: the intermediate planner's subgoal, as at deployment; goal: the goal itself")
    timeout_s: float = param(60.0, 0.1, 1e6, help="episode time limit in training [s]")
    collision_ends: bool = param(True, help="a collision ends the episode (the simulator's training mode)")
    goal_distance_min: float = param(3.0, 0.0, 1000.0, help="shortest straight-line start-goal distance [m]")
    goal_distance_max: float = param(10.0, 0.1, 1000.0, help="longest straight-line start-goal distance [m]")
    world_episodes: int = param(1, 1, 10**6, help="episodes played on one random world before a new one is drawn")
    obstacle_radius: tuple[float, float] = param((0.2, 0.3), 0.05, 2.0, help="dynamic obstacle radius range [m]")
    lane_fraction: float = param(0.0, 0.0, 1.0, help="share of the dynamic obstacles that go back and forth on "
                                 "a straight lane along or across the start-goal line (traffic the robot must "
                                 "meet head-on or cross); the rest wander randomly")
    lane_length: tuple[float, float] = param((3.0, 8.0), 0.5, 100.0, help="lane length range [m]")
    sparse_fraction: float = param(0.0, 0.0, 1.0, help="share of the episodes whose obstacle count is drawn "
                                   "uniformly from 0 to the stage's, so that few or no agents stay in the "
                                   "training data at the late stages")
    sim_threads: int = param(0, 0, 256, help="simulator threads (0: the simulator's choice; results do not depend on it)")
    observation: str = param("scan", choices=("scan", "agents"),
                             help="scan: ARENA's input (downsampled lidar + subgoal); agents: CADRL's (the "
                                  "obstacles' states + subgoal, no lidar; arena_planners.cadrl.observation)")
    max_agents: int = param(20, 1, 256, help="agents observation: agent slots (the closest in range are kept)")
    sense_range: float = param(6.0, 0.5, 100.0, help="agents observation: agents farther than this [m] are unseen")

    def __post_init__(self):
        if self.goal_distance_min > self.goal_distance_max:
            raise ValueError(f"goal_distance_min ({self.goal_distance_min}) must be <= goal_distance_max "
                             f"({self.goal_distance_max})")
        for name in ("obstacle_radius", "lane_length"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"key '{name}' = [{lo}, {hi}] must be [low, high] with low <= high")


DEFAULT_STAGE = Stage(index=0, obstacles=10, speed=0.2, boxes=3)


class ArenaWorlds:
    """The state of ``n`` training worlds; ``ArenaEnv`` and ``ArenaVectorEnv`` are views of it."""

    def __init__(self, n: int, env: EnvParams | None = None, worlds: WorldParams | None = None,
                 reward: RewardParams | None = None, robot: RobotParams | None = None, stage: Stage = DEFAULT_STAGE,
                 waypoint: WaypointParams | None = None, astar: AStarParams | None = None,
                 threads: int | None = None):
        self.n = int(n)
        self.env = env or EnvParams()
        self.world_params = worlds or WorldParams()
        self.reward_params = reward or RewardParams()
        self.robot = robot or RobotParams.load()
        self.stage = stage
        base = SimParams.load()
        sim_params = SimParams(mode="training" if self.env.collision_ends else "evaluation",
                               timeout_s=self.env.timeout_s, goal_radius=base.goal_radius,
                               contact_release=base.contact_release,
                               obstacle_wander_range=base.obstacle_wander_range,
                               obstacle_start_clearance=base.obstacle_start_clearance, record_trajectory=False)
        threads = threads if threads is not None else (self.env.sim_threads or None)
        self.sim = BatchedSimulation(self.robot, sim_params, self.n, threads=threads)
        self.waypoints = BatchedWaypoints(self.n, waypoint or WaypointParams.load())
        self.astar = AStarPlanner(self.robot, astar or AStarParams.load())
        self.range_max = self.robot.lidar_range_max
        self.v_max, self.w_max = self.robot.v_max, self.robot.w_max
        self.root = np.random.SeedSequence(0)
        self.episode = np.zeros(self.n, dtype=np.int64)
        self.world_age = np.zeros(self.n, dtype=np.int64)
        self.episode_stage = np.zeros(self.n, dtype=np.int64)
        self._worlds = [None] * self.n
        self._corridors: list[Corridor | None] = [None] * self.n
        self.drawer = EpisodeDrawer(self.env, self.world_params, self.robot.radius)
        self.subgoal = np.zeros((self.n, 2))
        if self.env.observation == "agents":
            size = cadrl_obs_size(self.env.max_agents)
            self.observation_space = spaces.Box(-np.inf, np.inf, (size,), dtype=np.float32)
        else:
            s = self.env.scan_size
            low = np.concatenate([np.zeros(s), [0.0, -np.pi]]).astype(np.float32)
            high = np.concatenate([np.full(s, self.range_max), [np.inf, np.pi]]).astype(np.float32)
            self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    # -- episodes ---------------------------------------------------------------------------------
    def seed(self, seed) -> None:
        self.root = as_seed_sequence(seed)
        self.episode[:] = 0
        self.world_age[:] = 0
        self._worlds = [None] * self.n

    def close(self) -> None:
        """Stop the simulator's threads."""
        self.sim.close()

    def reset_world(self, i: int) -> None:
        """Start the next episode of world i (a new random world every ``world_episodes`` episodes)."""
        ss = child(self.root, i, int(self.episode[i]))
        due = self._worlds[i] is None or self.world_age[i] >= self.env.world_episodes
        draw = self.drawer.draw(ss, self.stage, None if due else (self._worlds[i], self._corridors[i]))
        if draw.fresh:
            self._worlds[i], self._corridors[i] = draw.world, draw.corridor
            self.world_age[i] = 0
        scenario = Scenario(name=f"training_stage_{self.stage.index}", start=tuple(draw.start), goal=tuple(draw.goal),
                            obstacles=draw.groups, source="<training>")
        self.sim.reset_world(i, child(ss, 1), world=draw.world,
                             scenario=scenario, episode=int(self.episode[i]))
        self.waypoints.reset(i, draw.goal)
        self.episode_stage[i] = self.stage.index
        self.episode[i] += 1
        self.world_age[i] += 1

    # -- per step ---------------------------------------------------------------------------------
    def update_subgoals(self, mask: np.ndarray) -> None:
        """Subgoals of the worlds in ``mask`` for their current observation (replanning where asked)."""
        sim = self.sim
        if self.env.subgoal == "goal":
            self.subgoal[mask] = sim.goal[mask]
            return
        wp = self.waypoints
        reasons = wp.needs_plan(sim.pose, sim.stamp, mask)
        for i in np.flatnonzero(reasons):
            obs = sim.observation(int(i))
            try:
                path = self.astar.plan(self._worlds[i], obs.pose[:2], obs.goal, obs.scan_points())
            except PlanningError:
                wp.plan_failed(int(i), int(sim.stamp[i]))  # keep the old plan (or the goal); retry after t_lim
                continue
            wp.set_plan(int(i), path, int(sim.stamp[i]))
        self.subgoal[mask] = wp.update(sim.pose, sim.stamp, mask)[mask]

    def observations(self, idx=slice(None)) -> np.ndarray:
        sim, e = self.sim, self.env
        if e.observation == "agents":
            return agent_observation(sim.pose[idx], sim.vel[idx], self.subgoal[idx], sim.obstacles[idx],
                                     sim.n_obs[idx], self.robot.radius, e.max_agents, e.sense_range)
        return observation_vector(sim.scan[idx], sim.pose[idx], self.subgoal[idx], e.scan_size, self.range_max)

    def command(self, actions: np.ndarray) -> np.ndarray:
        """Normalised actions (n, 2) in [-1, 1] -> (v, w) commands in the robot's limits."""
        return action_to_command(np.asarray(actions).reshape(self.n, 2), self.v_max, self.w_max)

    def step(self, actions: np.ndarray):
        """Step every world; returns (obs, reward, terminated, truncated, reward terms, reason codes)."""
        prev_pos = self.sim.pose[:, :2].copy()
        prev_sub = self.subgoal.copy()
        r = self.sim.step(self.command(actions))
        self.update_subgoals(np.ones(self.n, dtype=bool))
        obs = self.observations()
        if self.env.observation == "agents":  # the danger zone is what the agent sees: the other agents
            min_clearance = np.minimum(nearest_clearance(obs, self.env.max_agents), self.range_max)
        else:
            min_clearance = np.minimum(r.scan.min(axis=1), self.range_max) - self.robot.radius
        terms = reward_terms(self.reward_params, prev_pos, r.pose[:, :2], prev_sub, min_clearance,
                             r.reason == GOAL, r.collided > 0, r.reason == TIMEOUT)
        return obs, total(terms), r.terminated, r.truncated, terms, r.reason


class ArenaEnv(gymnasium.Env):
    """One world (``Arena-v0``). kwargs: env, worlds, reward (params dataclasses), robot, stage
    (``Stage`` or {obstacles, speed, boxes})."""

    metadata = {"render_modes": []}

    def __init__(self, env: EnvParams | None = None, worlds: WorldParams | None = None,
                 reward: RewardParams | None = None, robot: RobotParams | None = None, stage=None):
        self.core = ArenaWorlds(1, env, worlds, reward, robot, _stage(stage), threads=1)
        self.observation_space = self.core.observation_space
        self.action_space = self.core.action_space

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.core.seed(seed)
        elif self.core.episode[0] == 0:
            self.core.seed(int(self.np_random.integers(2**62)))
        self.core.reset_world(0)
        self.core.update_subgoals(np.ones(1, dtype=bool))
        return self.core.observations()[0], {"episode_stage": int(self.core.episode_stage[0])}

    def close(self):
        self.core.close()

    def step(self, action):
        obs, rew, term, trunc, terms, reason = self.core.step(np.asarray(action).reshape(1, 2))
        info = {"reward_terms": {k: float(v[0]) for k, v in terms.items()}, "reason": SIM_REASONS[int(reason[0])]}
        return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), info


class ArenaVectorEnv(VectorEnv):
    """``num_envs`` worlds stepped in one call, same-step autoreset.

    ``step`` returns the new episode's first observation for worlds that just finished and puts
    their last one in ``info["final_obs"]`` (mask ``info["_final_obs"]``). ``info`` also holds
    ``reward_terms`` ({term: (n,)}), ``reason`` ((n,) codes into ``REASONS``, 0 while running) and
    ``episode_stage`` (the curriculum stage each finished episode was played at).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 64, env: EnvParams | None = None, worlds: WorldParams | None = None,
                 reward: RewardParams | None = None, robot: RobotParams | None = None, stage=None):
        self.core = ArenaWorlds(num_envs, env, worlds, reward, robot, _stage(stage))
        self.num_envs = int(num_envs)
        self.single_observation_space = self.core.observation_space
        self.single_action_space = self.core.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    def close_extras(self, **kwargs) -> None:
        self.core.close()

    def set_stage(self, stage: Stage) -> None:
        """Episodes starting from now on use ``stage`` (obstacles, speed, boxes)."""
        self.core.stage = stage

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self.core.seed(seed)
        for i in range(self.num_envs):
            self.core.reset_world(i)
        self.core.update_subgoals(np.ones(self.num_envs, dtype=bool))
        return self.core.observations(), {}

    def step(self, actions):
        obs, rew, term, trunc, terms, reason = self.core.step(actions)
        done = term | trunc
        info = {"reward_terms": terms, "reason": reason, "episode_stage": self.core.episode_stage.copy()}
        if done.any():
            final = np.zeros_like(obs)
            final[done] = obs[done]
            for i in np.flatnonzero(done):
                self.core.reset_world(int(i))
            self.core.update_subgoals(done)
            obs[done] = self.core.observations(done)
            info["final_obs"], info["_final_obs"] = final, done
        return obs, rew.astype(np.float32), term, trunc, info


def _stage(stage) -> Stage:
    if stage is None:
        return DEFAULT_STAGE
    if isinstance(stage, Stage):
        return stage
    walls = stage.get("walls")
    return Stage(index=int(stage.get("index", 0)), obstacles=int(stage["obstacles"]), speed=float(stage["speed"]),
                 boxes=int(stage.get("boxes", 0)), walls=None if walls is None else int(walls))


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="arena_planners.training.env:ArenaEnv",
                       vector_entry_point="arena_planners.training.env:ArenaVectorEnv")
