"""The simulator: one world (``Simulation``) or many stepped in one call (``BatchedSimulation``).

Both run the same compiled per-world step (``_step_world``): clip the command, move the
robot (walls block it), move the obstacles, update contacts, cast the lidar, check goal
and timeout. ``Simulation`` is a ``BatchedSimulation`` of one world stepped serially, so
the two give the same results bit for bit for the same worlds, scenarios and seeds.

State lives in per-world arrays (no per-world Python objects on the hot path); Python runs
per world only at resets and when an event happens. Grids of all worlds sit in one
distance-field stack: every world's grid is padded with occupied cells to the largest
(H, W) seen so far (a new larger world grows the stack once), and worlds that share a
``World`` object share one slot, so 64 copies of the office cost one grid.

Time is integer nanoseconds: each step adds ``robot.dt_ns`` to the world's stamp; a
reset continues from the last stamp + dt, so sim time never goes back.
"""
from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from arena_sim import obstacles as obstacles_mod
from arena_sim.collisions import block_motion, contact_update, wall_clearance
from arena_sim.episodes import draw_start_goal
from arena_sim.events import collision_event, episode_end_event, episode_start_event
from arena_sim.lidar import ANGLE_MIN, angle_increment, beam_table, scan_into
from arena_sim.params import PARAMS_DIR, load_params, param
from arena_sim.robot import clip_command, integrate, limits_array
from arena_sim.scenario import Scenario
from arena_sim.seeds import as_seed_sequence, child, seed_json
from arena_sim.types import Observation, RobotParams
from arena_sim.world import World

SIM_PARAMS_FILE = PARAMS_DIR / "simulator.yaml"
RUNNING, GOAL, TIMEOUT, COLLISION = 0, 1, 2, 3
REASONS = ("running", "goal", "timeout", "collision")
MIN_RANDOM_BUFFER = 4096


@dataclass(frozen=True)
class SimParams:
    """Simulator core parameters (params/simulator.yaml, node section ``simulator``)."""

    mode: str = param("evaluation", choices=("evaluation", "training"),
                      help="evaluation: collisions are counted, the episode runs to goal or timeout; "
                           "training: a collision ends the episode")
    timeout_s: float = param(180.0, 0.1, 3600.0, help="episode time limit [s]")
    goal_radius: float = param(0.3, 0.01, 5.0, help="goal reached when the robot centre is this close [m]")
    contact_release: float = param(0.05, 0.0, 1.0, help="a contact ends when the gap exceeds this [m]")
    obstacle_wander_range: float = param(8.0, 0.5, 100.0,
                                         help="random-motion obstacles pick targets within this half-size [m]")
    obstacle_start_clearance: float = param(1.0, 0.0, 20.0,
                                            help="random obstacles spawn at least this far from the robot start [m]")
    record_trajectory: bool = param(True, help="keep the trajectory for episode_end "
                                          "(a (timeout_s / dt + 1) x 4 buffer per world; switch off for training)")

    @classmethod
    def load(cls, path=SIM_PARAMS_FILE, overrides: dict | None = None) -> "SimParams":
        return load_params(cls, path, "simulator", overrides)


# --- compiled step ------------------------------------------------------------------------
# The step's state in named groups of per-world arrays (index = world); numba reads them as
# typed tuples, so the kernel names what it uses instead of taking 40 positional arguments.
class StepConstants(NamedTuple):
    """What a step reads and never writes: robot limits and size, simulator parameters, beams."""
    limits: np.ndarray  # robot.limits_array
    radius: float
    range_max: float
    goal_radius: float
    release: float  # contact released above this clearance [m]
    wander: float  # random-motion obstacles: wander range [m]
    dt: float
    dt_ns: int
    timeout_steps: int
    training: bool  # a collision ends the episode
    record: bool  # record the trajectory
    beam_cos: np.ndarray
    beam_sin: np.ndarray


class Grids(NamedTuple):
    """The distance-field stack and where each world's grid sits in it."""
    stack: np.ndarray  # (slots, H, W)
    slot: np.ndarray  # (n,)
    geo: np.ndarray  # (n, 3): origin x, origin y, resolution


class Robots(NamedTuple):
    pose: np.ndarray  # (n, 3)
    vel: np.ndarray  # (n, 2)
    goal: np.ndarray  # (n, 2)
    stamp: np.ndarray  # (n,) int ns
    steps: np.ndarray
    path_m: np.ndarray
    running: np.ndarray
    status: np.ndarray
    wall_contact: np.ndarray


class Obstacles(NamedTuple):
    """Every world's obstacles (first ``count[i]`` rows valid) and their random-number buffers."""
    count: np.ndarray  # (n,)
    state: np.ndarray  # (n, K, 5): x, y, vx, vy, radius
    speed: np.ndarray
    kind: np.ndarray
    target: np.ndarray
    prev: np.ndarray
    wp: np.ndarray
    nwp: np.ndarray
    wpi: np.ndarray
    wdir: np.ndarray
    active: np.ndarray
    trig: np.ndarray
    contact: np.ndarray  # (n, K) bool
    rbuf: np.ndarray  # (n, B) random numbers
    rpos: np.ndarray  # (n,) next unread
    refill_at: np.ndarray  # (n,) refill once rpos passes this


class StepOutputs(NamedTuple):
    traj: np.ndarray  # (n, T, 4): t, x, y, theta
    scan: np.ndarray  # (n, beams) float32
    new_wall: np.ndarray  # (n,) a wall contact started this step
    new_obs: np.ndarray  # (n, K) an obstacle contact started this step
    n_new: np.ndarray  # (n,) contacts started this step


@njit(cache=True)
def _step_world(i, cmd, c, grids, robots, ob, out):
    """One control step of world i: ``c`` StepConstants, then Grids, Robots, Obstacles, StepOutputs."""
    out.new_wall[i] = False
    out.n_new[i] = 0
    for k in range(ob.state.shape[1]):
        out.new_obs[i, k] = False
    if not robots.running[i]:
        robots.status[i] = RUNNING
        return
    radius, release, dt = c.radius, c.release, c.dt
    dist = grids.stack[grids.slot[i]]
    ox, oy, res = grids.geo[i, 0], grids.geo[i, 1], grids.geo[i, 2]
    pose, vel = robots.pose, robots.vel
    x, y, th = pose[i, 0], pose[i, 1], pose[i, 2]
    # Robot.
    v, w = clip_command(cmd[i, 0], cmd[i, 1], vel[i, 0], vel[i, 1], c.limits)
    nx, ny, nth = integrate(x, y, th, v, w, dt)
    bx, by, blocked, clear = block_motion(dist, ox, oy, res, x, y, nx, ny, radius, radius + release + 2.0 * res)
    if blocked:  # the wall stopped it: report the velocity it achieved
        v = ((bx - x) * math.cos(th) + (by - y) * math.sin(th)) / dt
    robots.path_m[i] += math.sqrt((bx - x) * (bx - x) + (by - y) * (by - y))
    pose[i, 0] = bx
    pose[i, 1] = by
    pose[i, 2] = nth
    vel[i, 0] = v
    vel[i, 1] = w
    # Obstacles (triggers see the robot where it was at the start of the step).
    no = ob.count[i]
    obs = ob.state
    ob.rpos[i] = obstacles_mod.move_obstacles(no, obs[i], ob.speed[i], ob.kind[i], ob.target[i], ob.prev[i],
                                              ob.wp[i], ob.nwp[i], ob.wpi[i], ob.wdir[i], ob.active[i], ob.trig[i],
                                              x, y, dist, ox, oy, res, c.wander, dt, ob.rbuf[i], ob.rpos[i])
    # Contacts.
    contact, started = contact_update(robots.wall_contact[i], clear - radius, blocked, release)
    robots.wall_contact[i] = contact
    if started:
        out.new_wall[i] = True
        out.n_new[i] += 1
    for k in range(no):
        ddx = obs[i, k, 0] - bx
        ddy = obs[i, k, 1] - by
        gap = math.sqrt(ddx * ddx + ddy * ddy) - radius - obs[i, k, 4]
        contact, started = contact_update(ob.contact[i, k], gap, False, release)
        ob.contact[i, k] = contact
        if started:
            out.new_obs[i, k] = True
            out.n_new[i] += 1
    # Lidar.
    scan = out.scan
    scan_into(scan[i], dist, ox, oy, res, bx, by, nth, c.range_max, obs[i], no, c.beam_cos, c.beam_sin,
              np.empty(scan.shape[1]))
    robots.steps[i] += 1
    robots.stamp[i] += c.dt_ns
    steps = robots.steps[i]
    if c.record:
        j = min(steps, out.traj.shape[1] - 1)
        out.traj[i, j, 0] = steps * dt
        out.traj[i, j, 1] = bx
        out.traj[i, j, 2] = by
        out.traj[i, j, 3] = nth
    gx = robots.goal[i, 0] - bx
    gy = robots.goal[i, 1] - by
    st = RUNNING
    if c.training and out.n_new[i] > 0:
        st = COLLISION
    elif gx * gx + gy * gy <= c.goal_radius * c.goal_radius:
        st = GOAL
    elif steps >= c.timeout_steps:
        st = TIMEOUT
    robots.status[i] = st
    if st != RUNNING:
        robots.running[i] = False


@njit(cache=True, nogil=True)
def _step_range(lo, hi, cmd, c, grids, robots, ob, out):
    """Step worlds lo..hi-1; True when a world's random buffer needs a refill.

    The groups arrive as plain tuples, in their NamedTuple's field order, and are named here:
    numba's dispatcher types a plain tuple of arrays in C, a NamedTuple in Python (about 1 us
    per array per call, 15 % of a one-world step). Releases the GIL: threads may step disjoint
    ranges at once.
    """
    c, grids, robots = StepConstants(*c), Grids(*grids), Robots(*robots)
    ob, out = Obstacles(*ob), StepOutputs(*out)
    low = False
    for i in range(lo, hi):
        _step_world(i, cmd, c, grids, robots, ob, out)
        if ob.rpos[i] > ob.refill_at[i]:
            low = True
    return low


# --- batched simulator ---------------------------------------------------------------------
@dataclass(frozen=True)
class BatchStep:
    """Result of one ``BatchedSimulation.step`` (copies; index = world).

    ``obstacles`` is (n, K, 5) with the first ``n_obstacles[i]`` rows of world i valid.
    ``reason`` holds codes into ``REASONS`` (0 while running). ``events[i]`` lists the
    events of world i (usually empty).
    """

    stamp: np.ndarray  # (n,) int64 ns
    pose: np.ndarray  # (n, 3)
    velocity: np.ndarray  # (n, 2)
    scan: np.ndarray  # (n, beams) float32
    goal: np.ndarray  # (n, 2)
    obstacles: np.ndarray  # (n, K, 5)
    n_obstacles: np.ndarray  # (n,)
    terminated: np.ndarray  # (n,) bool: goal or (training) collision
    truncated: np.ndarray  # (n,) bool: timeout
    reason: np.ndarray  # (n,) int
    collided: np.ndarray  # (n,) int: contacts started this step
    events: list


class BatchedSimulation:
    """``n_worlds`` independent episodes stepped in one compiled call.

    ``worlds`` / ``scenarios`` (one object or one per world) set the initial worlds;
    ``reset_world(i, seed, world=None, scenario=None)`` starts a new episode in world i,
    optionally on a new World/Scenario (cheap: a World already in the stack is reused).
    ``step(cmd)`` takes (n, 2) commands (v, w) and returns a ``BatchStep``. Worlds whose
    episode has ended are frozen (not stepped) until reset. ``threads`` splits the worlds
    over that many threads (default: one per core, at least 8 worlds each); results do
    not depend on it.
    """

    def __init__(self, robot: RobotParams, params: SimParams, n_worlds: int, worlds=None, scenarios=None,
                 threads: int | None = None):
        if n_worlds < 1:
            raise ValueError("n_worlds must be >= 1")
        self.robot, self.params, self.n = robot, params, int(n_worlds)
        if threads is None:  # threads pay off from about 8 worlds per thread
            threads = min(os.cpu_count() or 1, self.n // 8)
        self.threads = max(1, min(int(threads), self.n))
        self._pool = ThreadPoolExecutor(self.threads - 1, thread_name_prefix="arena-sim") if self.threads > 1 else None
        self.beams = robot.lidar_beams
        self.angle_increment = angle_increment(self.beams)
        self._beam_cos, self._beam_sin = beam_table(self.beams)
        self.timeout_steps = int(math.ceil(params.timeout_s / robot.control_dt - 1e-9))
        self._constants = tuple(StepConstants(
            limits=limits_array(robot), radius=float(robot.radius), range_max=float(robot.lidar_range_max),
            goal_radius=float(params.goal_radius), release=float(params.contact_release),
            wander=float(params.obstacle_wander_range), dt=float(robot.control_dt), dt_ns=int(robot.dt_ns),
            timeout_steps=self.timeout_steps, training=params.mode == "training",
            record=bool(params.record_trajectory), beam_cos=self._beam_cos, beam_sin=self._beam_sin))
        n = self.n
        self._worlds: list[World | None] = [None] * n
        self._scenarios: list[Scenario | None] = [None] * n
        self._slot_world: list[World | None] = []
        self._groups = None  # the kernel's argument groups, built at the first step
        self._dstack = np.zeros((0, 1, 1))
        self._slot = np.zeros(n, dtype=np.int64)
        self._geo = np.zeros((n, 3))
        self._geo[:, 2] = 1.0
        self.pose = np.zeros((n, 3))
        self.vel = np.zeros((n, 2))
        self.goal = np.zeros((n, 2))
        self.stamp = np.zeros(n, dtype=np.int64)
        self._started = np.zeros(n, dtype=bool)
        self.steps = np.zeros(n, dtype=np.int64)
        self.path_m = np.zeros(n)
        self.running = np.zeros(n, dtype=bool)
        self.status = np.zeros(n, dtype=np.int64)
        self.wall_contact = np.zeros(n, dtype=bool)
        self.n_obs = np.zeros(n, dtype=np.int64)
        self.collisions = np.zeros(n, dtype=np.int64)
        self.done = np.zeros(n, dtype=bool)
        self._alloc_obstacles(0, 1, MIN_RANDOM_BUFFER)
        traj_len = self.timeout_steps + 1 if params.record_trajectory else 1
        self._traj = np.zeros((n, traj_len, 4))
        self.scan = np.full((n, self.beams), np.inf, dtype=np.float32)
        self._new_wall = np.zeros(n, dtype=bool)
        self._n_new = np.zeros(n, dtype=np.int64)
        self._rng_buf: list[np.random.Generator | None] = [None] * n
        self._buf_len = np.zeros(n, dtype=np.int64)
        self._refill_at = np.zeros(n, dtype=np.int64)
        self.episode = np.zeros(n, dtype=np.int64)
        self._collision_positions: list[list] = [[] for _ in range(n)]
        self._cmd = np.zeros((n, 2))
        if worlds is not None:
            worlds = worlds if isinstance(worlds, (list, tuple)) else [worlds] * n
            scenarios = scenarios if isinstance(scenarios, (list, tuple)) else [scenarios] * n
            if len(worlds) != n or len(scenarios) != n:
                raise ValueError(f"need {n} worlds and scenarios, got {len(worlds)} and {len(scenarios)}")
            for i in range(n):
                self._worlds[i], self._scenarios[i] = worlds[i], scenarios[i]
                self._place_world(i, worlds[i])

    def close(self) -> None:
        """Stop the worker threads (the simulator stays usable single-threaded)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
            self.threads = 1

    # --- storage ---------------------------------------------------------------------
    def _alloc_obstacles(self, k: int, m: int, b: int) -> None:
        """(Re)allocate obstacle arrays for K = k obstacles, M = m waypoints, b random numbers."""
        n, old = self.n, getattr(self, "_obs", None)
        new = {
            "_obs": np.zeros((n, k, 5)), "_speed": np.zeros((n, k)), "_kind": np.full((n, k), -1, dtype=np.int64),
            "_target": np.zeros((n, k, 2)), "_prev": np.zeros((n, k, 2)), "_wp": np.zeros((n, k, m, 2)),
            "_nwp": np.zeros((n, k), dtype=np.int64), "_wpi": np.zeros((n, k), dtype=np.int64),
            "_wdir": np.ones((n, k), dtype=np.int64), "_active": np.zeros((n, k), dtype=bool),
            "_trig": np.zeros((n, k, 3)), "_obs_contact": np.zeros((n, k), dtype=bool),
            "_new_obs": np.zeros((n, k), dtype=bool), "_rbuf": np.zeros((n, b)), "_rpos": np.zeros(n, dtype=np.int64),
        }
        if old is not None:
            for name, arr in new.items():
                cur = getattr(self, name)
                sl = tuple(slice(0, s) for s in cur.shape)
                arr[sl] = cur
        for name, arr in new.items():
            setattr(self, name, arr)
        self._groups = None  # the kernel's argument groups hold the old arrays

    def _ensure_capacity(self, k: int, m: int, b: int) -> None:
        K, M, B = self._obs.shape[1], self._wp.shape[2], self._rbuf.shape[1]
        if k > K or m > M or b > B:
            self._alloc_obstacles(max(k, K), max(m, M), max(b, B))

    def _place_world(self, i: int, world: World) -> None:
        """Point world i at a slot of the distance-field stack holding ``world``'s grid."""
        for s, wref in enumerate(self._slot_world):
            if wref is world:
                self._slot[i] = s
                break
        else:
            h, w = world.distance.shape
            _, H, W = self._dstack.shape
            if h > H or w > W or not self._slot_world:
                # Grow the stack; padding is occupied (distance 0), so padded worlds see walls there.
                H2, W2 = max(h, H if self._slot_world else 1), max(w, W if self._slot_world else 1)
                grown = np.zeros((len(self._slot_world), H2, W2))
                grown[:, :H, :W] = self._dstack[:, :H2, :W2]
                self._dstack = grown
                H, W = H2, W2
            used = {int(self._slot[j]) for j in range(self.n) if j != i and self._worlds[j] is not None
                    and self._worlds[j] is not world}
            free = [s for s in range(len(self._slot_world)) if s not in used]
            if free:
                s = free[0]
            else:
                s = len(self._slot_world)
                self._dstack = np.concatenate([self._dstack, np.zeros((1, H, W))])
                self._slot_world.append(None)
            self._dstack[s] = 0.0
            self._dstack[s, :h, :w] = world.distance
            self._slot_world[s] = world
            self._slot[i] = s
        self._geo[i] = (world.origin[0], world.origin[1], world.resolution)
        self._groups = None  # the stack may have grown

    # --- episodes --------------------------------------------------------------------
    def reset_world(self, i: int, seed, world: World | None = None, scenario: Scenario | None = None,
                    episode: int = 0) -> tuple[Observation, list[dict]]:
        """Start episode ``episode`` in world i from ``seed`` (int or numpy SeedSequence).

        Returns the first observation of world i and its events (the ``episode_start``).
        """
        if world is not None:
            self._worlds[i] = world
            self._place_world(i, world)
        if scenario is not None:
            self._scenarios[i] = scenario
        world, scenario = self._worlds[i], self._scenarios[i]
        if world is None or scenario is None:
            raise ValueError(f"world {i} has no World/Scenario yet; pass world= and scenario=")
        ss = as_seed_sequence(seed)
        rng_episode = np.random.default_rng(child(ss, 0))
        rng_obstacles = np.random.default_rng(child(ss, 1))
        self._rng_buf[i] = np.random.default_rng(child(ss, 2))
        start, goal = draw_start_goal(world, scenario, self.robot.radius, rng_episode)
        spawned = obstacles_mod.spawn(world, scenario, start, self.robot.radius, rng_obstacles,
                                      self.params.obstacle_start_clearance)
        k = spawned["obs"].shape[0]
        blen = max(MIN_RANDOM_BUFFER, 4 * obstacles_mod.draws_per_step(k))
        self._ensure_capacity(k, spawned["wp"].shape[1], blen)
        for name in ("obs", "speed", "kind", "target", "prev", "nwp", "wpi", "wdir", "active", "trig"):
            arr = getattr(self, "_" + name)
            arr[i] = 0 if name != "kind" else -1
            arr[i, :k] = spawned[name]
        self._wp[i] = 0.0
        self._wp[i, :k, :spawned["wp"].shape[1]] = spawned["wp"]
        self._obs_contact[i] = False
        self.n_obs[i] = k
        self._buf_len[i] = blen
        self._refill_at[i] = blen - obstacles_mod.draws_per_step(k)
        self._refill(i)
        self.pose[i] = start
        self.vel[i] = 0.0
        self.goal[i] = goal
        if self._started[i]:
            self.stamp[i] += self.robot.dt_ns
        self._started[i] = True
        self.steps[i] = 0
        self.path_m[i] = 0.0
        self.collisions[i] = 0
        self.running[i] = True
        self.done[i] = False
        self.status[i] = RUNNING
        self.wall_contact[i] = False
        self.episode[i] = episode
        self._collision_positions[i] = []
        self._traj[i, 0] = (0.0, start[0], start[1], start[2])
        w = world
        scan_into(self.scan[i], self._dstack[self._slot[i]], w.origin[0], w.origin[1], w.resolution,
                  start[0], start[1], start[2], self.robot.lidar_range_max, self._obs[i], k,
                  self._beam_cos, self._beam_sin, np.empty(self.beams))
        event = episode_start_event(episode, scenario.name, seed_json(ss), start, goal, self.stamp[i])
        return self.observation(i), [event]

    def _refill(self, i: int) -> None:
        b = int(self._buf_len[i])
        self._rbuf[i, :b] = self._rng_buf[i].random(b)
        self._rpos[i] = 0

    def step(self, cmd) -> BatchStep:
        """Advance every running world by one control step with commands ``cmd`` (n, 2)."""
        self._step_arrays(cmd)
        events = [[] for _ in range(self.n)]
        for i in np.flatnonzero(self._n_new | (self.status != RUNNING)):
            events[i] = self._events(int(i))
        st = self.status
        return BatchStep(stamp=self.stamp.copy(), pose=self.pose.copy(), velocity=self.vel.copy(),
                         scan=self.scan.copy(), goal=self.goal.copy(), obstacles=self._obs.copy(),
                         n_obstacles=self.n_obs.copy(), terminated=(st == GOAL) | (st == COLLISION),
                         truncated=st == TIMEOUT, reason=st.copy(), collided=self._n_new.copy(), events=events)

    def _step_arrays(self, cmd) -> None:
        cmd = np.ascontiguousarray(cmd, dtype=np.float64)
        if cmd.shape != (self.n, 2):
            raise ValueError(f"cmd must have shape ({self.n}, 2), got {cmd.shape}")
        if self._groups is None:  # growing the grid stack or the obstacle arrays replaced arrays
            self._groups = (self._constants, tuple(Grids(self._dstack, self._slot, self._geo)),
                            tuple(Robots(self.pose, self.vel, self.goal, self.stamp, self.steps, self.path_m,
                                         self.running, self.status, self.wall_contact)),
                            tuple(Obstacles(self.n_obs, self._obs, self._speed, self._kind, self._target,
                                            self._prev, self._wp, self._nwp, self._wpi, self._wdir, self._active,
                                            self._trig, self._obs_contact, self._rbuf, self._rpos, self._refill_at)),
                            tuple(StepOutputs(self._traj, self.scan, self._new_wall, self._new_obs, self._n_new)))
        args = (cmd,) + self._groups
        if self._pool is None:
            low = _step_range(0, self.n, *args)
        else:
            # Disjoint world ranges on worker threads (the kernel releases the GIL); each world's
            # result is the same as in the serial loop.
            bounds = np.linspace(0, self.n, self.threads + 1).astype(int)
            futures = [self._pool.submit(_step_range, int(lo), int(hi), *args)
                       for lo, hi in zip(bounds[1:-1], bounds[2:])]
            low = _step_range(int(bounds[0]), int(bounds[1]), *args)
            for f in futures:
                low = f.result() or low
        if low:
            # Before the next step each world holds at least one step's worth of random numbers.
            for i in np.flatnonzero(self._rpos > self._refill_at):
                self._refill(int(i))

    def _events(self, i: int) -> list[dict]:
        """Collision events of world i from the last step, then its episode_end if terminal."""
        out = []
        stamp = int(self.stamp[i])
        ep = int(self.episode[i])
        pos = [float(self.pose[i, 0]), float(self.pose[i, 1])]
        if self._n_new[i]:
            if self._new_wall[i]:
                out.append(collision_event(ep, stamp, "wall", -1, pos))
            for k in np.flatnonzero(self._new_obs[i]):
                out.append(collision_event(ep, stamp, "obstacle", k, pos))
            self.collisions[i] += int(self._n_new[i])
            self._collision_positions[i].extend([pos] * int(self._n_new[i]))
        if self.status[i] != RUNNING:
            out.append(self._episode_end(i, REASONS[int(self.status[i])]))
        return out

    def _episode_end(self, i: int, reason: str) -> dict:
        self.done[i] = True
        self.running[i] = False
        n = int(self.steps[i])
        traj = self._traj[i, :n + 1].tolist() if self.params.record_trajectory else []
        return episode_end_event(self.episode[i], self.stamp[i], reason, n * self.robot.control_dt, self.path_m[i],
                                 self.collisions[i], traj, [list(p) for p in self._collision_positions[i]])

    def end_world(self, i: int, reason: str) -> dict:
        """End world i's episode from outside (``stalled``, ``aborted``); returns episode_end."""
        if reason not in ("goal", "timeout", "stalled", "aborted", "collision"):
            raise ValueError(f"unknown episode end reason {reason!r}")
        if not self.running[i]:
            raise RuntimeError(f"world {i} has no running episode to end")
        return self._episode_end(i, reason)

    # --- views ---------------------------------------------------------------------
    @property
    def obstacles(self) -> np.ndarray:
        """(n, K, 5) x, y, vx, vy, radius of every world's obstacles now; world i's first
        ``n_obs[i]`` rows are real (a read-only view)."""
        view = self._obs.view()
        view.flags.writeable = False
        return view

    def observation(self, i: int) -> Observation:
        """Observation of world i now (copies)."""
        k = int(self.n_obs[i])
        return Observation(stamp=int(self.stamp[i]), pose=self.pose[i].copy(), velocity=self.vel[i].copy(),
                           scan=self.scan[i].copy(), angle_min=ANGLE_MIN, angle_increment=self.angle_increment,
                           range_max=self.robot.lidar_range_max, goal=self.goal[i].copy(),
                           obstacles=self._obs[i, :k].copy(), range_min=self.robot.lidar_range_min)

    def world(self, i: int) -> World | None:
        return self._worlds[i]

    def scenario(self, i: int) -> Scenario | None:
        return self._scenarios[i]

    def wall_clearance(self, i: int) -> float:
        """Exact distance [m] from world i's robot centre to the nearest wall (for tests/tools)."""
        ox, oy, res = self._geo[i]
        return float(wall_clearance(self._dstack[self._slot[i]], ox, oy, res, self.pose[i, 0], self.pose[i, 1], 1e9))


class Simulation:
    """One world: ``reset(seed, episode) -> (obs, events)``, ``step(v, w) -> (obs, events)``.

    A one-world ``BatchedSimulation`` stepped serially, so both give the same bits.
    """

    def __init__(self, world: World, scenario: Scenario, robot: RobotParams | None = None,
                 params: SimParams | None = None):
        self.robot = robot or RobotParams.load()
        self.params = params or SimParams.load()
        self.world, self.scenario = world, scenario
        self._b = BatchedSimulation(self.robot, self.params, 1, [world], [scenario], threads=1)
        self._cmd = np.zeros((1, 2))
        self._has_episode = False

    @property
    def done(self) -> bool:
        return bool(self._b.done[0])

    @property
    def stamp(self) -> int:
        return int(self._b.stamp[0])

    @property
    def episode(self) -> int:
        return int(self._b.episode[0])

    def reset(self, seed, episode: int = 0) -> tuple[Observation, list[dict]]:
        out = self._b.reset_world(0, seed, episode=episode)
        self._has_episode = True
        return out

    def step(self, v: float, w: float) -> tuple[Observation, list[dict]]:
        if not self._has_episode or self._b.done[0]:
            raise RuntimeError("no episode running: call reset() first")
        self._cmd[0, 0] = v
        self._cmd[0, 1] = w
        self._b._step_arrays(self._cmd)
        b = self._b
        events = b._events(0) if (b._n_new[0] or b.status[0] != RUNNING) else []
        return b.observation(0), events

    def end(self, reason: str) -> dict:
        """End the running episode from outside (``stalled``, ``aborted``); returns episode_end."""
        return self._b.end_world(0, reason)

    def wall_clearance(self) -> float:
        return self._b.wall_clearance(0)
