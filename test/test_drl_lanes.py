"""Lane obstacles of the training worlds: back-and-forth traffic along or across the start-goal line."""
import numpy as np
import pytest

from arena_planners.training.curriculum import Stage
from arena_planners.training.env import ArenaWorlds, EnvParams
from arena_sim.errors import ConfigError
from arena_sim.obstacles import RANDOM, YOYO, route_clear
from arena_sim.params import from_mapping

STAGE = Stage(index=3, obstacles=6, speed=0.2, boxes=3, walls=5)


def _cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _episodes(lane_fraction, n=40, seed=3):
    aw = ArenaWorlds(4, stage=STAGE, env=EnvParams(lane_fraction=lane_fraction))
    aw.seed(seed)
    made = []
    real = aw.drawer.lanes

    def spy(world, start, goal, count, speed, rng):
        lanes = real(world, start, goal, count, speed, rng)
        made.append((world, np.asarray(start), np.asarray(goal), count, lanes))
        return lanes

    aw.drawer.lanes = spy
    for e in range(n):
        aw.reset_world(e % 4)
    return aw, made


def test_lanes_are_clear_of_walls_start_away_from_the_robot_and_meet_the_start_goal_line():
    aw, made = _episodes(0.5)
    asked = sum(m[3] for m in made)
    got = sum(len(m[4]) for m in made)
    assert asked == 40 * 3 and got >= 0.8 * asked  # most lanes fit between the walls
    for world, start, goal, _, lanes in made:
        for g in lanes:
            route = np.asarray(g.waypoints)
            assert g.motion == "waypoints" and g.mode == "yoyo" and g.count == 1 and g.speed == STAGE.speed
            assert route_clear(world, route, "yoyo", g.radius[1])
            assert np.linalg.norm(route[0] - start[:2]) >= aw.robot.radius + g.radius[1] + 1.0
            assert 3.0 * 0.3 - 1e-9 <= np.linalg.norm(route[1] - route[0]) <= 8.0 + 1e-9
            # the lane's line passes through a point of the start-goal segment (at 0.2-0.9 of it)
            a, b = route
            d, s = (b - a) / np.linalg.norm(b - a), goal - start[:2]
            if abs(_cross(d, s / np.linalg.norm(s))) < 1e-6:  # along the line
                off = start[:2] - a
                assert abs(_cross(d, off)) < 1e-6
            else:
                t = np.linalg.solve(np.stack([d, -s], axis=1), start[:2] - a)
                assert 0.2 - 1e-6 <= t[1] <= 0.9 + 1e-6

def test_the_simulator_moves_lane_obstacles_on_their_route_and_the_rest_randomly():
    aw, made = _episodes(0.5, n=4)
    lanes = made[-1][4]  # the last reset was of world 3
    assert aw.sim.observation(3).obstacles.shape[0] == STAGE.obstacles
    kinds = aw.sim._kind[3][:STAGE.obstacles]
    assert int(np.sum(kinds == YOYO)) == len(lanes) and int(np.sum(kinds == RANDOM)) == STAGE.obstacles - len(lanes)

def test_without_lanes_every_obstacle_wanders():
    _, made = _episodes(0.0, n=8)
    assert all(m[3] == 0 and m[4] == [] for m in made)


@pytest.mark.parametrize("mapping, needle", [
    ({"lane_fraction": 1.5}, "lane_fraction"),
    ({"lane_fraction": -0.1}, "lane_fraction"),
    ({"lane_length": [8.0, 3.0]}, "lane_length"),
    ({"lane_length": [0.1, 3.0]}, "lane_length"),
])
def test_bad_lane_parameters_are_named(mapping, needle):
    with pytest.raises(ConfigError, match=needle):
        from_mapping(EnvParams, mapping, "drl_train.yaml [env]")


def _counts(sparse_fraction, n=60):
    drawer = ArenaWorlds(1, stage=STAGE, env=EnvParams(lane_fraction=0.5, sparse_fraction=sparse_fraction)).drawer
    return [sum(g.count for g in drawer.draw(np.random.SeedSequence([5, e]), STAGE).groups) for e in range(n)]


def test_sparse_episodes_draw_their_obstacle_count_from_zero_to_the_stages():
    assert _counts(0.0) == [STAGE.obstacles] * 60
    every = _counts(1.0)
    assert set(every) <= set(range(STAGE.obstacles + 1)) and 0 in every and len(set(every)) >= 4
    some = _counts(0.3)
    assert 0.1 * 60 <= sum(c < STAGE.obstacles for c in some) <= 0.5 * 60


def test_a_bad_sparse_fraction_is_named():
    with pytest.raises(ConfigError, match="sparse_fraction"):
        from_mapping(EnvParams, {"sparse_fraction": 1.2}, "cadrl_train.yaml [env]")
