"""Corridor training worlds: a corridor with rooms on both sides, start and goal in rooms at its
two ends, and lanes of obstacles going back and forth along it (the office pattern, drawn at random)."""
import numpy as np
import pytest

from arena_planners.astar import AStarPlanner
from arena_planners.training.curriculum import Stage
from arena_planners.training.env import ArenaWorlds, EnvParams
from arena_planners.training.worlds import WorldParams, corridor_world
from arena_sim.errors import ConfigError
from arena_sim.obstacles import route_clear
from arena_sim.params import from_mapping
from arena_sim.types import RobotParams

STAGE = Stage(index=4, obstacles=8, speed=0.2, boxes=3, walls=5)


def _band(world, c):
    """The corridor's free cells as a (rows, cols) boolean grid in the horizontal frame."""
    occ = world.occupied.T if c.vertical else world.occupied
    res = world.resolution
    j0, j1 = int(np.ceil((c.centre - c.width / 2) / res)) + 1, int(np.floor((c.centre + c.width / 2) / res)) - 1
    return occ, j0, j1


def test_a_corridor_world_has_a_free_corridor_between_two_walls_across_the_whole_world():
    p = WorldParams(corridor_probability=1.0)
    vertical = set()
    for seed in range(30):
        world, c = corridor_world(p, np.random.default_rng(seed), boxes=4)
        vertical.add(c.vertical)
        occ, j0, j1 = _band(world, c)
        assert p.corridor_width[0] <= c.width <= p.corridor_width[1]
        inner = occ[j0:j1 + 1, 4:-4]  # inside the border
        assert not inner.any(), seed  # nothing (no box, no divider) stands in the corridor
        res = world.resolution
        t = p.wall_thickness  # rows through the middle of the two corridor walls
        below = occ[int((c.centre - c.width / 2 - t / 2) / res), 4:-4]
        above = occ[int((c.centre + c.width / 2 + t / 2) / res), 4:-4]
        # both corridor walls are mostly wall, with two or three doors (gaps) each
        for wall in (below, above):
            assert 0.5 < wall.mean() < 1.0, seed
            doors = np.count_nonzero(np.diff(wall.astype(int)) == -1) + (not wall[0])
            assert 2 <= doors <= 3, (seed, doors)
        assert world.width_m == pytest.approx(p.size) and res == p.resolution
    assert vertical == {True, False}


def test_start_and_goal_lie_in_rooms_at_opposite_ends_and_the_way_runs_along_the_corridor():
    aw = ArenaWorlds(4, stage=STAGE, env=EnvParams(lane_fraction=0.5), worlds=WorldParams(corridor_probability=1.0))
    aw.seed(5)
    planner = AStarPlanner(RobotParams.load())
    size = aw.world_params.size
    in_corridor = []
    for e in range(16):
        i = e % 4
        aw.reset_world(i)
        world, c = aw._worlds[i], aw._corridors[i]
        assert c is not None
        obs = aw.sim.observation(i)
        start, goal = obs.pose[:2], obs.goal

        def frame(xy):
            return (xy[1], xy[0]) if c.vertical else (xy[0], xy[1])
        (sa, sx), (ga, gx) = frame(start), frame(goal)
        assert {sa < 0.3 * size, ga < 0.3 * size} == {True, False} and {sa > 0.7 * size, ga > 0.7 * size} == {True, False}
        for across in (sx, gx):  # in a room, not in the corridor
            assert abs(across - c.centre) > c.width / 2
        assert (sx - c.centre) * (gx - c.centre) < 0  # on opposite sides
        path = planner.plan(world, start, goal)  # reachable (A* raises PlanningError otherwise)
        dense = np.concatenate([np.linspace(a, b, 20) for a, b in zip(path[:-1], path[1:])])
        across = np.array([frame(p)[1] for p in dense])
        in_corridor.append(np.mean(np.abs(across - c.centre) < c.width / 2))
    # Most ways run along the corridor (rooms have one door, onto it); a few cross it near its middle
    # (a crossing spends about width / length, some 0.1-0.15, of the way in it). With the Burger
    # the ways spend 0.22-0.48 of their length in the corridor.
    assert np.mean(np.array(in_corridor) > 0.2) >= 0.75, in_corridor


def test_corridor_lanes_run_along_the_corridor_clear_of_its_walls_with_every_lane_obstacle():
    aw = ArenaWorlds(2, stage=STAGE, env=EnvParams(lane_fraction=0.5), worlds=WorldParams(corridor_probability=1.0))
    aw.seed(9)
    lanes_seen = set()
    for e in range(12):
        i = e % 2
        aw.reset_world(i)
        world, c = aw._worlds[i], aw._corridors[i]
        rng = np.random.default_rng(e)
        lanes = aw.drawer.corridor_lanes(c, 4, 0.2, rng)
        assert sum(g.count for g in lanes) == 4
        lanes_seen.add(len(lanes))
        for g in lanes:
            route = np.asarray(g.waypoints)
            assert g.motion == "waypoints" and g.mode == "yoyo" and g.speed == 0.2
            axis = 1 if c.vertical else 0
            assert route[0, 1 - axis] == pytest.approx(route[1, 1 - axis])  # parallel to the corridor
            assert abs(route[0, 1 - axis] - c.centre) <= c.width / 2 - g.radius[1]
            assert abs(route[1, axis] - route[0, axis]) > 0.5 * aw.world_params.size
            assert route_clear(world, route, "yoyo", g.radius[1])
        assert aw.sim.observation(i).obstacles.shape[0] == STAGE.obstacles
    assert lanes_seen == {1, 2, 3}
    assert aw.drawer.corridor_lanes(c, 0, 0.2, np.random.default_rng(0)) == []


def test_corridor_probability_mixes_the_two_kinds_and_zero_draws_none():
    for prob, expect in ((0.0, {False}), (0.5, {True, False}), (1.0, {True})):
        aw = ArenaWorlds(4, stage=STAGE, worlds=WorldParams(corridor_probability=prob))
        aw.seed(2)
        kinds = set()
        for e in range(24):
            aw.reset_world(e % 4)
            kinds.add(aw._corridors[e % 4] is not None)
        assert kinds == expect, prob


def test_bad_corridor_parameters_are_refused_with_the_key_named():
    with pytest.raises(ConfigError, match="corridor_width"):
        from_mapping(WorldParams, {"corridor_probability": 0.5, "corridor_width": [3.0, 2.0]}, "worlds")
    with pytest.raises(ConfigError, match="corridor_width"):  # no room left for rooms
        from_mapping(WorldParams, {"size": 6.0, "corridor_probability": 0.5, "corridor_width": [2.0, 3.2]}, "worlds")
    with pytest.raises(ConfigError, match="corridor_probability"):
        from_mapping(WorldParams, {"corridor_probability": 1.5}, "worlds")
