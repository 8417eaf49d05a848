"""The gymnasium environment: API, seeds, reward info, and the batched intermediate planner."""
import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from arena_planners.astar import AStarParams, AStarPlanner
from arena_planners.drl.observation import observation_vector
from arena_planners.drl.reward import TERMS, RewardParams
from arena_planners.drl.subgoals import REASONS, BatchedWaypoints
from arena_planners.training import env as arena_env
from arena_planners.training.curriculum import Stage
from arena_planners.training.env import ArenaEnv, ArenaVectorEnv, EnvParams
from arena_planners.training.worlds import WorldParams, random_world
from arena_sim.errors import ConfigError, PlanningError
from arena_sim.params import from_mapping
from arena_sim.types import RobotParams
from arena_waypoint.waypoint import WaypointGenerator, WaypointParams

SMALL = Stage(index=0, obstacles=3, speed=0.2, boxes=2, walls=3)


def test_registered_and_passes_the_env_checker():
    assert arena_env.ENV_ID in gymnasium.registry
    env = gymnasium.make("Arena-v0", stage={"obstacles": 3, "speed": 0.2, "boxes": 2})
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=5)
    assert obs.shape == (346,) and env.observation_space.contains(obs)
    env.close()


def test_single_env_seed_reproduces_and_steps_report_every_reward_term():
    a, b = ArenaEnv(stage=SMALL), ArenaEnv(stage=SMALL)
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    np.testing.assert_array_equal(oa, ob)
    for _ in range(30):
        ra = a.step(np.array([0.5, 0.2], dtype=np.float32))
        rb = b.step(np.array([0.5, 0.2], dtype=np.float32))
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1]
        terms = ra[4]["reward_terms"]
        assert set(terms) == set(TERMS)
        assert ra[1] == pytest.approx(sum(terms.values()), rel=1e-6, abs=1e-6)
        if ra[2] or ra[3]:
            break


def test_vector_env_observation_reward_and_autoreset():
    n = 6
    env = ArenaVectorEnv(n, stage=SMALL, env=EnvParams(timeout_s=3.0), reward=RewardParams(timeout=-5.0))
    obs, _ = env.reset(seed=3)
    assert obs.shape == (n, 346) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    core = env.core
    np.testing.assert_array_equal(obs, observation_vector(core.sim.scan, core.sim.pose, core.subgoal, 344, 3.5))
    seen_done = seen_timeout = False
    for _ in range(40):
        prev_pos, prev_sub = core.sim.pose[:, :2].copy(), core.subgoal.copy()
        obs, rew, term, trunc, info = env.step(np.tile([0.0, 0.1], (n, 1)))
        terms = info["reward_terms"]
        np.testing.assert_allclose(rew, sum(terms[k] for k in TERMS), rtol=1e-6, atol=1e-6)
        running = ~(term | trunc)
        # Progress against the previous step's subgoal, for worlds still in their episode.
        d = np.linalg.norm(prev_pos - prev_sub, axis=1) - np.linalg.norm(core.sim.pose[:, :2] - prev_sub, axis=1)
        expect = np.where(d >= 0, 0.25 * d, 0.4 * d)
        np.testing.assert_allclose(terms["progress"][running], expect[running], atol=1e-12)
        if (term | trunc).any():
            seen_done = True
            done = term | trunc
            assert info["_final_obs"].tolist() == done.tolist()
            assert set(info["reason"][done]) <= {1, 2, 3}
            # The timeout term is on (reward.timeout) only where the time limit ended the episode.
            np.testing.assert_array_equal(terms["timeout"] != 0, info["reason"] == 2)
            seen_timeout = seen_timeout or bool((info["reason"] == 2).any())
            # The returned observation is the new episode's first one.
            assert core.sim.steps[done].max() == 0
    assert seen_done and seen_timeout  # 3 s timeout = 30 steps


def test_vector_env_is_reproducible_from_its_seed():
    def run():
        env = ArenaVectorEnv(4, stage=SMALL)
        out = [env.reset(seed=9)[0]]
        rng = np.random.default_rng(0)
        for _ in range(25):
            out.append(env.step(rng.uniform(-1, 1, size=(4, 2)))[0])
        return np.stack(out)
    np.testing.assert_array_equal(run(), run())


def test_full_scan_option_and_goal_subgoal_option():
    env = ArenaVectorEnv(2, stage=SMALL, env=EnvParams(scan_size=360, subgoal="goal"))
    obs, _ = env.reset(seed=1)
    assert obs.shape == (2, 362)
    np.testing.assert_array_equal(env.core.subgoal, env.core.sim.goal)


def test_training_worlds_are_random_and_never_the_evaluation_maps():
    p = WorldParams()
    rng = np.random.default_rng(0)
    a, b = random_world(p, rng, boxes=3), random_world(p, rng, boxes=3)
    assert a.shape == b.shape == (240, 240)
    assert (a.occupied != b.occupied).any()
    assert a.name == "training"
    empty = random_world(p, rng, boxes=0, walls_max=0)
    inner = empty.occupied[10:-10, 10:-10]
    assert not inner.any()  # stage 0: an empty room


@pytest.mark.parametrize("mapping, key", [({"subgoal": "path"}, "subgoal"), ({"scan_size": 0}, "scan_size"),
                                          ({"goal_distance_min": 5.0, "goal_distance_max": 2.0}, "goal_distance_min")])
def test_bad_env_params(mapping, key):
    with pytest.raises(ConfigError, match=key):
        from_mapping(EnvParams, mapping, "drl_train.yaml")


def test_batched_waypoints_match_the_waypoint_generator_step_for_step():
    """Drive 8 worlds with a noisy controller; the batched planner and one WaypointGenerator per
    world get the same plans and must answer the same replan reasons and subgoals."""
    robot = RobotParams.load()
    wparams = WaypointParams.load()
    n = 8
    env = ArenaVectorEnv(n, stage=Stage(0, 4, 0.3, 3, 5), env=EnvParams(subgoal="goal", timeout_s=40.0))
    env.reset(seed=21)
    core, sim = env.core, env.core.sim
    astar = AStarPlanner(robot, AStarParams.load())
    batched = BatchedWaypoints(n, wparams, max_points=4)  # small: exercises growing the path arrays
    gens = [WaypointGenerator(wparams) for _ in range(n)]
    for i in range(n):
        batched.reset(i, sim.goal[i])
        gens[i].reset(sim.goal[i])
    rng = np.random.default_rng(4)
    counts = {r: 0 for r in REASONS}
    active = np.ones(n, dtype=bool)
    for step in range(150):
        reasons = batched.needs_plan(sim.pose, sim.stamp, active)
        for i in np.flatnonzero(active):
            expect = gens[i].needs_plan(sim.pose[i], int(sim.stamp[i]))
            assert REASONS[reasons[i]] == (expect or "none"), (step, i)
            counts[expect or "none"] += 1
            if expect:
                obs = sim.observation(int(i))
                try:
                    path = astar.plan(core._worlds[i], obs.pose[:2], obs.goal, obs.scan_points())
                except PlanningError:
                    gens[i].plan_failed(int(sim.stamp[i]))
                    batched.plan_failed(int(i), int(sim.stamp[i]))
                else:
                    gens[i].set_plan(path, int(sim.stamp[i]))
                    batched.set_plan(int(i), path, int(sim.stamp[i]))
        sub = batched.update(sim.pose, sim.stamp, active)
        for i in np.flatnonzero(active):
            np.testing.assert_allclose(sub[i], gens[i].update(sim.pose[i], int(sim.stamp[i]))[0], atol=1e-9)
        # Head for the subgoal with noise, sometimes stop (stuck), sometimes wander off (off course).
        ang = np.arctan2(sub[:, 1] - sim.pose[:, 1], sub[:, 0] - sim.pose[:, 0]) - sim.pose[:, 2]
        ang = (ang + np.pi) % (2 * np.pi) - np.pi
        v = np.where(rng.random(n) < 0.3, 0.0, 0.3) * (np.abs(ang) < 0.8)
        if 60 <= step < 100:
            v[:3] = 0.0  # stand still long enough to count as stuck
        w = np.clip(2.0 * ang + rng.normal(0, 1.5, n), -2.7, 2.7)
        sim.step(np.stack([v, w], axis=1))
        active = ~sim.done
    assert counts["initial"] == n and counts["stuck"] > 0 and sum(counts.values()) > 500
