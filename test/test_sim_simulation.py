"""Simulation: determinism from a seed, batched == single bit for bit, time, episode metrics."""
import json
import math

import numpy as np
import pytest

from arena_sim.scenario import Scenario, resolve_scenario
from arena_sim.simulation import BatchedSimulation, SimParams, Simulation
from arena_sim.types import RobotParams
from arena_sim.world import World
from sim_helpers import box_world, scenario

ROBOT = RobotParams.load()


def weave(k, i=0):
    return 0.3, 1.5 * math.sin(0.07 * k + i)


def run(sim, seed, n, episode=0):
    obs, ev = sim.reset(seed, episode)
    out = [(obs, ev)]
    for k in range(n):
        if sim.done:
            break
        out.append(sim.step(*weave(k)))
    return out


def same(a, b):
    (oa, ea), (ob, eb) = a, b
    return (oa.stamp == ob.stamp and np.array_equal(oa.pose, ob.pose) and np.array_equal(oa.velocity, ob.velocity)
            and np.array_equal(oa.scan, ob.scan) and np.array_equal(oa.obstacles, ob.obstacles)
            and np.array_equal(oa.goal, ob.goal) and ea == eb)


@pytest.fixture(scope="module")
def office():
    world = World.from_name_or_path("office")
    return world, Scenario.random(world, 10, 0.3, ROBOT)


def test_same_seed_same_episode_bit_for_bit(office):
    world, sc = office
    a = run(Simulation(world, sc, ROBOT, SimParams()), 7, 400)
    b = run(Simulation(world, sc, ROBOT, SimParams()), 7, 400)
    assert len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    c = run(Simulation(world, sc, ROBOT, SimParams()), 8, 5)
    assert not np.array_equal(a[0][0].pose, c[0][0].pose)
    # A SeedSequence reused by the same simulator gives the same episode again.
    sim = Simulation(world, sc, ROBOT, SimParams())
    ss = np.random.SeedSequence([3, 1, 4])
    first, second = run(sim, ss, 50), run(sim, ss, 50)
    assert all(np.array_equal(x[0].scan, y[0].scan) and np.array_equal(x[0].obstacles, y[0].obstacles)
               for x, y in zip(first, second))
    assert first[0][1][0]["seed"] == [3, 1, 4]


def test_random_start_goal_meet_min_path_distance_and_obstacles_move(office):
    world, sc = office
    from arena_sim.episodes import geodesic_distance, largest_component

    sim = Simulation(world, sc, ROBOT, SimParams())
    for seed in range(3):
        obs, ev = sim.reset(seed)
        d = geodesic_distance(world, largest_component(world, ROBOT.radius), obs.pose[:2])
        gx, gy = world.world_to_cell(obs.goal)
        assert sc.min_path_distance <= d[gy, gx] < np.inf
        assert sim.wall_clearance() >= ROBOT.radius
        assert obs.obstacles.shape == (10, 5) and np.all(obs.scan.dtype == np.float32)
        o2, _ = sim.step(0.0, 0.0)
        assert np.all(np.hypot(o2.obstacles[:, 2], o2.obstacles[:, 3]) == pytest.approx(0.3))


def test_time_never_goes_back_and_metrics():
    world = box_world()
    sc = scenario(world, start=[1.0, 1.0, 0.0], goal=[2.0, 1.0])
    sim = Simulation(world, sc, ROBOT, SimParams())
    obs, ev = sim.reset(0)
    assert obs.stamp == 0 and ev[0]["type"] == "episode_start" and ev[0]["stamp"] == 0
    stamps, ev = [obs.stamp], []
    while not sim.done:
        obs, ev = sim.step(0.3, 0.0)
        stamps.append(obs.stamp)
    assert np.all(np.diff(stamps) == ROBOT.dt_ns)
    end = ev[-1]
    assert end["type"] == "episode_end" and end["reason"] == "goal" and end["stamp"] == obs.stamp
    traj = np.array(end["trajectory"])
    assert traj.shape == (len(stamps), 4) and traj[0].tolist() == [0.0, 1.0, 1.0, 0.0]
    assert end["path_m"] == pytest.approx(np.sum(np.hypot(*np.diff(traj[:, 1:3], axis=0).T)))
    assert end["time_s"] == pytest.approx((len(stamps) - 1) * 0.1)
    assert math.hypot(*(obs.pose[:2] - [2.0, 1.0])) <= SimParams().goal_radius
    json.dumps(end)
    # Velocity and acceleration limits: first step 0.25 m/s (2.5 m/s^2 * 0.1 s), then 0.3.
    assert np.diff(traj[:3, 1]) == pytest.approx([0.025, 0.03])
    obs2, ev2 = sim.reset(1, episode=1)
    assert obs2.stamp == obs.stamp + ROBOT.dt_ns and ev2[0]["episode"] == 1
    obs3, _ = sim.step(99.0, -99.0)
    assert obs3.velocity.tolist() == pytest.approx([0.25, -0.32])


def _worlds():
    office = World.from_name_or_path("office")
    w_e, s_e = resolve_scenario("empty", obstacles=20, robot=ROBOT)
    small = box_world(6.0, 3.5, origin=(-2.0, 1.0), name="small")  # non-square, offset
    s_small = scenario(small, start="random", goal="random", min_path_distance=3.0,
                       obstacles=[{"count": 3, "speed": 0.4}])
    return [(office, Scenario.random(office, 10, 0.3, ROBOT)), (w_e, s_e), (small, s_small)]


@pytest.mark.parametrize("threads", [1, 3])
def test_batched_equals_single_bit_for_bit(threads):
    params = SimParams(timeout_s=8.0)
    ws = _worlds()
    singles = [Simulation(w, s, ROBOT, params) for w, s in ws]
    batch = BatchedSimulation(ROBOT, params, len(ws), [w for w, _ in ws], [s for _, s in ws], threads=threads)
    seeds = [11, 12, 13]
    for i, sim in enumerate(singles):
        o1, e1 = sim.reset(seeds[i])
        o2, e2 = batch.reset_world(i, seeds[i])
        assert same((o1, e1), (o2, e2))
    n_resets = 0
    for k in range(200):
        cmds = np.array([weave(k, i) for i in range(len(ws))])
        out = batch.step(cmds)
        for i, sim in enumerate(singles):
            obs, ev = sim.step(*cmds[i])
            n = out.n_obstacles[i]
            assert obs.stamp == out.stamp[i]
            assert np.array_equal(obs.pose, out.pose[i]) and np.array_equal(obs.velocity, out.velocity[i])
            assert np.array_equal(obs.scan, out.scan[i]) and np.array_equal(obs.obstacles, out.obstacles[i, :n])
            assert ev == out.events[i]
            assert bool(out.truncated[i] or out.terminated[i]) == sim.done
            if sim.done:
                n_resets += 1
                seed = 100 * k + i
                assert same(sim.reset(seed, episode=k), batch.reset_world(i, seed, episode=k))
    assert n_resets >= 6  # 8 s episodes: every world was reset a few times


def test_reset_world_swaps_in_new_world_and_scenario():
    ws = _worlds()
    params = SimParams()
    batch = BatchedSimulation(ROBOT, params, 2, ws[0][0], ws[0][1])
    small, s_small = ws[2]
    batch.reset_world(0, 5)
    o_b, _ = batch.reset_world(1, 5, world=small, scenario=s_small)
    sim = Simulation(small, s_small, ROBOT, params)
    o_s, _ = sim.reset(5)
    assert np.array_equal(o_b.scan, o_s.scan) and np.array_equal(o_b.pose, o_s.pose)
    for k in range(30):
        out = batch.step(np.array([weave(k), weave(k)]))
        obs, _ = sim.step(*weave(k))
        assert np.array_equal(out.scan[1], obs.scan) and np.array_equal(out.pose[1], obs.pose)
    # Every office world shares one grid slot.
    big = BatchedSimulation(ROBOT, params, 8, ws[0][0], ws[0][1])
    assert big._dstack.shape[0] == 1


def test_bad_seed_and_command_shape():
    world = box_world()
    sc = scenario(world, start=[1.0, 1.0, 0.0], goal=[2.0, 1.0])
    sim = Simulation(world, sc, ROBOT, SimParams())
    with pytest.raises(ValueError):
        sim.reset(-1)
    with pytest.raises(RuntimeError):
        sim.step(0.1, 0.0)
    b = BatchedSimulation(ROBOT, SimParams(), 2, world, sc)
    with pytest.raises(ValueError):
        b.step(np.zeros((3, 2)))


def test_sim_params_file_and_bad_values(tmp_path):
    from arena_sim.errors import ConfigError

    p = SimParams.load()
    assert p.mode == "evaluation" and p.timeout_s == 180.0 and p.contact_release == 0.05
    f = tmp_path / "sim.yaml"
    f.write_text("simulator:\n  ros__parameters:\n    mode: racing\n")
    with pytest.raises(ConfigError, match=f"{f}: key 'mode'.*evaluation, training"):
        SimParams.load(f)
    f.write_text("simulator:\n  ros__parameters:\n    timeout: 10\n")
    with pytest.raises(ConfigError, match="unknown key 'timeout'"):
        SimParams.load(f)
    with pytest.raises(ConfigError, match="goal_radius"):
        SimParams.load(overrides={"goal_radius": -1.0})
