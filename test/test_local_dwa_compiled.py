"""DWA's compiled loops (arena_planners/dwa_compiled.py, and geometry.resample_polyline, which
MPC and TEB share) against the numpy formulation they replaced (arena_planners/dwa_numpy.py):
the same command, bit for bit, and the same arrays."""
from __future__ import annotations

import numpy as np
import pytest

from arena_eval.episode import run_episode
from arena_planners import dwa, dwa_numpy
from arena_planners import dwa_compiled as fast
from arena_planners.astar import AStarParams, AStarPlanner
from arena_planners.geometry import resample_polyline, scan_points_robot, segment_lengths, to_robot_frame
from arena_sim.scenario import resolve_scenario
from arena_sim.simulation import SimParams, Simulation
from arena_sim.types import Observation, RobotParams
from arena_waypoint.waypoint import WaypointGenerator, WaypointParams

ROBOT = RobotParams.load()


def same(a, b) -> bool:
    return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)


class Checker:
    """Drives with the compiled DWA and recomputes every command with the numpy formulation."""

    def __init__(self):
        self.planner = dwa.DWAPlanner(ROBOT)
        self.calls = self.mismatches = 0

    def reset(self):
        self.planner.reset()

    def compute(self, obs):
        cmd = self.planner.compute(obs)
        self.calls += 1
        self.mismatches += cmd != dwa_numpy.compute(self.planner, obs)
        return cmd


@pytest.mark.parametrize("map_name, obstacles, speed", [("office", 20, 0.3), ("empty", 10, 0.2)])
def test_same_command_as_numpy_along_episodes(map_name, obstacles, speed):
    world, scenario = resolve_scenario(map_name, obstacles=obstacles, speed=speed, robot=ROBOT)
    sim = Simulation(world, scenario, ROBOT, SimParams.load(overrides={"timeout_s": 30.0}))
    checker = Checker()
    for e in range(2):
        run_episode(sim, WaypointGenerator(WaypointParams.load()), AStarPlanner(ROBOT, AStarParams.load()), checker,
                    np.random.SeedSequence([11, 0, e]), e, wire="none")
    assert checker.calls > 300
    assert checker.mismatches == 0


def random_observation(rng) -> Observation:
    """Scans with no-return beams, hits inside the margin and beyond range, plans with repeated
    points: the inputs where the formulations could part."""
    beams = int(rng.choice([360, 90]))
    scan = rng.uniform(0.05, 4.0, beams).astype(np.float32)
    scan[rng.random(beams) < 0.2] = np.inf
    if rng.random() < 0.3:  # something close: the infeasible-start and blocked branches
        scan[rng.integers(beams, size=5)] = rng.uniform(0.1, 0.25, 5)
    pose = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi)])
    n = int(rng.integers(1, 12))
    plan = pose[:2] + np.cumsum(rng.normal(0, 0.3, (n, 2)), axis=0)
    if n > 2 and rng.random() < 0.3:
        plan[1] = plan[0]  # a zero-length segment
    subgoal = plan[-1] if rng.random() < 0.7 else plan[-1] + rng.normal(0, 0.5, 2)
    return Observation(stamp=0, pose=pose, velocity=np.array([rng.uniform(-0.05, 0.35), rng.uniform(-3, 3)]),
                       scan=scan, angle_min=float(-np.pi), angle_increment=float(2 * np.pi / beams), range_max=3.5,
                       goal=subgoal, subgoal=subgoal, local_plan=plan if rng.random() < 0.9 else None,
                       range_min=0.12)


def test_same_command_as_numpy_on_random_observations():
    rng = np.random.default_rng(3)
    planner = dwa.DWAPlanner(ROBOT)
    for _ in range(400):
        obs = random_observation(rng)
        assert planner.compute(obs) == dwa_numpy.compute(planner, obs)


def test_samples_and_grid_match_numpy():
    rng = np.random.default_rng(4)
    windows = [(-0.3, 0.3, 9), (-2.7, 2.7, 15), (-1.0, 1.0, 3), (0.0, 0.3, 9), (0.3, 0.3, 9), (-0.2, -0.1, 5)]
    windows += [(rng.uniform(-3, 0), rng.uniform(0, 3), int(rng.integers(2, 30))) for _ in range(300)]
    for lo, hi, n in windows:
        assert same(fast.samples(lo, hi, n), dwa_numpy.samples(lo, hi, n)), (lo, hi, n)
    v, w = fast.velocity_grid(-0.1, 0.3, 9, -2.7, 2.0, 15)
    vs, ws = dwa_numpy.samples(-0.1, 0.3, 9), dwa_numpy.samples(-2.7, 2.0, 15)
    assert same(v, np.repeat(vs, len(ws))) and same(w, np.tile(ws, len(vs)))


def test_geometry_kernels_match_numpy():
    rng = np.random.default_rng(5)
    for _ in range(300):
        obs = random_observation(rng)
        assert same(scan_points_robot(obs), dwa_numpy.scan_points_robot(obs))
        line = rng.normal(0, 1, (int(rng.integers(1, 40)), 2))
        if len(line) > 3:
            line[2] = line[1]
        spacing = float(rng.choice([0.05, 0.1, 0.5, 5.0]))
        assert same(resample_polyline(line, spacing), dwa_numpy.resample_polyline(line, spacing))
        assert same(segment_lengths(line), np.linalg.norm(np.diff(line, axis=0), axis=1))
        assert same(fast.to_robot(line, obs.pose), to_robot_frame(line, obs.pose))
        v, w = rng.uniform(-0.3, 0.3, 50), rng.uniform(-2.7, 2.7, 50)
        w[:5] = 0.0
        x, y, _ = dwa.arc_ends(v, w, 2.0)
        assert all(same(a, b) for a, b in zip(fast.arc_end_points(v, w, 2.0), (x, y)))


def test_split_hits_matches_numpy():
    rng = np.random.default_rng(6)
    for _ in range(300):
        pts = rng.uniform(-3, 3, (int(rng.integers(0, 200)), 2))
        reach_sq, exact_sq, margin_sq = rng.uniform(1, 9), rng.uniform(0, 1), rng.uniform(0, 0.2)
        near_x, near_y, near_r2, outside, inside = fast.split_hits(pts, reach_sq, exact_sq, margin_sq, 0.08)
        r2 = np.einsum("ij,ij->i", pts, pts)
        keep = r2 <= reach_sq
        near, r2 = pts[keep], r2[keep]
        if not len(near):
            assert near_r2 == np.inf and len(outside) == len(inside) == 0
            continue
        i = int(np.argmin(r2))
        assert (near_x, near_y, near_r2) == (near[i, 0], near[i, 1], r2[i])
        close = r2 <= exact_sq
        thin = np.vstack([near[close], dwa_numpy.thin_points(near[~close], 0.08)])
        in_margin = np.einsum("ij,ij->i", thin, thin) < margin_sq
        assert same(outside, thin[~in_margin]) and same(inside, thin[in_margin])
