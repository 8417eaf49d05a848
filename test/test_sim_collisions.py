"""Collision counting: walls block and count once, grazing does not double count, training ends."""
import math

import numpy as np
import pytest

from arena_sim.simulation import BatchedSimulation, SimParams, Simulation
from arena_sim.types import RobotParams
from sim_helpers import box_world, scenario

ROBOT = RobotParams.load()


def drive(sim, v, w, n):
    events = []
    for _ in range(n):
        obs, ev = sim.step(v, w)
        events += ev
    return obs, events


def test_wall_blocks_robot_and_counts_once_per_contact():
    world = box_world()  # inner face of the right wall at x = 3.95
    sim = Simulation(world, scenario(world, start=[1.0, 1.0, 0.0], goal=[0.5, 1.6]), ROBOT, SimParams())
    sim.reset(0)
    obs, ev = drive(sim, 0.3, 0.0, 150)
    assert obs.pose[0] <= 3.95 - ROBOT.radius + 1e-9
    assert obs.pose[0] == pytest.approx(3.95 - ROBOT.radius, abs=1e-4)
    assert sim.wall_clearance() >= ROBOT.radius - 1e-9
    hits = [e for e in ev if e["type"] == "collision"]
    assert len(hits) == 1 and hits[0]["with"] == "wall" and hits[0]["id"] == -1
    # Turn round in place (still in contact), drive 0.3 m away, turn back and hit again.
    obs, ev = turn_to(sim, math.pi)
    assert [e for e in ev if e["type"] == "collision"] == []
    obs, ev = drive(sim, 0.3, 0.0, 10)
    assert sim.wall_clearance() - ROBOT.radius > 0.05
    obs, ev = turn_to(sim, 0.0)
    obs, ev = drive(sim, 0.3, 0.0, 40)
    assert len([e for e in ev if e["type"] == "collision"]) == 1
    end = sim.end("aborted")
    assert end["collisions"] == 2 and len(end["collision_positions"]) == 2
    assert end["reason"] == "aborted" and sim.done
    with pytest.raises(RuntimeError):
        sim.end("stalled")


def test_robot_cannot_pass_through_a_thin_wall():
    world = box_world(6.0, 2.0)
    occ = world.occupied.copy()
    occ[:, 60] = True  # one-cell wall at x in [3.0, 3.05]
    from arena_sim.world import World

    world = World(occupied=occ, resolution=0.05, origin=(0.0, 0.0))
    fast = RobotParams.load(overrides={"v_max": 5.0, "acc_v": 50.0})
    sim = Simulation(world, scenario(world, fast, start=[2.0, 1.0, 0.0], goal=[1.0, 1.0]), fast, SimParams())
    sim.reset(0)
    obs, ev = drive(sim, 5.0, 0.0, 20)  # 0.5 m per step, more than the wall and the robot's radius
    assert obs.pose[0] < 3.0 - fast.radius + 1e-9
    assert sum(e["type"] == "collision" for e in ev) == 1


def turn_to(sim, heading):
    """Rotate in place to ``heading`` with a P controller; returns the last obs and all events."""
    obs, events = sim.step(0.0, 0.0)
    for _ in range(100):
        err = math.remainder(heading - obs.pose[2], 2 * math.pi)
        if abs(err) < 1e-3 and abs(obs.velocity[1]) < 1e-3:
            break
        obs, ev = sim.step(0.0, 3.0 * err)
        events += ev
    return obs, events


def _gaps_rule(gaps, release):
    """Reference counting rule: count when gap <= 0 starts, release only above ``release``."""
    n, contact = 0, False
    for g in gaps:
        if contact and g > release:
            contact = False
        elif not contact and g <= 0.0:
            contact, n = True, n + 1
    return n


@pytest.mark.parametrize("far_gap,expected_min", [(0.04, 1), (0.10, 3)])
def test_grazing_obstacle_counts_per_contact_not_per_step(far_gap, expected_min):
    world = box_world()
    r_robot, r_obs = ROBOT.radius, 0.2
    near_x = 1.0 + r_robot + r_obs - 0.01
    far_x = 1.0 + r_robot + r_obs + far_gap
    sc = scenario(world, start=[1.0, 1.0, 0.0], goal=[0.5, 1.6], obstacles=[
        {"count": 1, "radius": r_obs, "speed": 0.02, "motion": "waypoints",
         "waypoints": [[near_x, 1.0], [far_x, 1.0]], "mode": "yoyo"}])
    sim = Simulation(world, sc, ROBOT, SimParams())
    sim.reset(0)
    gaps, n_events = [], 0
    for _ in range(300):
        obs, ev = sim.step(0.0, 0.0)
        gaps.append(math.hypot(*(obs.obstacles[0, :2] - obs.pose[:2])) - r_robot - r_obs)
        n_events += sum(e["type"] == "collision" and e["with"] == "obstacle" for e in ev)
    assert min(gaps) < 0.0 < max(gaps)
    assert n_events == _gaps_rule(gaps, 0.05) >= expected_min
    if far_gap < 0.05:
        assert n_events == 1


def test_training_mode_collision_ends_episode():
    world = box_world()
    sc = scenario(world, start=[1.0, 1.0, 0.0], goal=[0.5, 1.6])
    sim = Simulation(world, sc, ROBOT, SimParams(mode="training"))
    sim.reset(0)
    ev = []
    while not sim.done:
        _, ev = sim.step(0.3, 0.0)
    assert [e["type"] for e in ev] == ["collision", "episode_end"]
    assert ev[-1]["reason"] == "collision" and ev[-1]["collisions"] == 1
    with pytest.raises(RuntimeError):
        sim.step(0.3, 0.0)
    b = BatchedSimulation(ROBOT, SimParams(mode="training"), 1, world, sc)
    b.reset_world(0, 0)
    for _ in range(200):
        out = b.step(np.array([[0.3, 0.0]]))
        if out.terminated[0]:
            break
    assert out.terminated[0] and not out.truncated[0] and out.reason[0] == 3


def test_evaluation_mode_goes_on_after_collision_until_timeout():
    world = box_world()
    sc = scenario(world, start=[3.0, 1.0, 0.0], goal=[0.5, 1.6])
    sim = Simulation(world, sc, ROBOT, SimParams(timeout_s=6.0))
    sim.reset(0)
    types = []
    while not sim.done:
        _, ev = sim.step(0.3, 0.0)
        types += [e["type"] for e in ev]
    assert types == ["collision", "episode_end"]
    assert ev[-1]["reason"] == "timeout" and ev[-1]["time_s"] == pytest.approx(6.0)
    assert ev[-1]["collisions"] == 1 and len(ev[-1]["trajectory"]) == 61
