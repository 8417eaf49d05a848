"""Scenario files: shipped patterns, resolution rules, overrides and every bad-input error."""
import math
from pathlib import Path

import numpy as np
import pytest

from arena_sim.errors import ArenaError, ScenarioError
from arena_sim.episodes import geodesic_distance, largest_component
from arena_sim.params import MAPS_DIR
from arena_sim.scenario import Scenario, resolve_scenario
from arena_sim.simulation import SimParams, Simulation
from arena_sim.types import RobotParams
from arena_sim.world import World
from sim_helpers import box_world

ROBOT = RobotParams.load()


@pytest.fixture(scope="module")
def office():
    return World.from_name_or_path("office")


def _reference_dijkstra(mask, sy, sx, res):
    """Textbook Dijkstra on the 8-connected grid without corner cutting (the hand-written search
    geodesic_distance replaced by scipy.sparse.csgraph)."""
    import heapq
    h, w = mask.shape
    dist = np.full((h, w), np.inf)
    dist[sy, sx] = 0.0
    heap = [(0.0, sy, sx)]
    while heap:
        d, y, x = heapq.heappop(heap)
        if d > dist[y, x]:
            continue
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                ny, nx = y + dy, x + dx
                if (dy, dx) == (0, 0) or not (0 <= ny < h and 0 <= nx < w) or not mask[ny, nx]:
                    continue
                if dy and dx and not (mask[y, nx] and mask[ny, x]):
                    continue
                nd = d + (res * math.sqrt(2.0) if dy and dx else res)
                if nd < dist[ny, nx]:
                    dist[ny, nx] = nd
                    heapq.heappush(heap, (nd, ny, nx))
    return dist


def test_geodesic_distance_is_dijkstra_on_the_free_cells_bit_for_bit():
    """Random masks (speckle and boxes, several resolutions): the same distances, to the last bit,
    so start/goal draws (a path-distance threshold) do not move."""
    rng = np.random.default_rng(12)
    for trial in range(60):
        h, w = (int(v) for v in rng.integers(2, 40, size=2))
        if trial % 2:
            mask = rng.random((h, w)) > rng.uniform(0.0, 0.6)
        else:
            mask = np.ones((h, w), dtype=bool)
            for _ in range(int(rng.integers(0, 8))):
                y0, x0 = int(rng.integers(0, h)), int(rng.integers(0, w))
                mask[y0:y0 + int(rng.integers(1, 8)), x0:x0 + int(rng.integers(1, 8))] = False
        cells = np.argwhere(mask)
        if len(cells) == 0:
            continue
        res = float(rng.choice([0.025, 0.05, 0.07, 0.1]))
        world = World(occupied=np.zeros((h, w), dtype=bool), resolution=res, origin=(-1.0, 2.0), name="t", source="")
        sy, sx = (int(v) for v in cells[rng.integers(len(cells))])
        d = geodesic_distance(world, mask, world.cell_to_world(np.array([sx, sy])))
        assert np.array_equal(d, _reference_dijkstra(mask, sy, sx, res)), trial


@pytest.mark.parametrize("map_name,n", [("office", 5), ("office", 10), ("office", 20),
                                        ("empty", 5), ("empty", 10), ("empty", 20)])
def test_shipped_scenarios_load_with_long_fixed_paths(map_name, n):
    world, sc = resolve_scenario(map_name, obstacles=n, robot=ROBOT)
    assert sc.name == f"{map_name}_obstacles_{n}" and sc.n_obstacles == n
    assert Path(sc.source) == MAPS_DIR / map_name / "scenarios" / f"obstacles_{n}.yaml"
    d = geodesic_distance(world, largest_component(world, ROBOT.radius), sc.start[:2])
    gx, gy = world.world_to_cell(np.array(sc.goal))
    lo, hi = (20.0, 30.0) if map_name == "office" else (19.0, 30.0)
    assert lo <= d[gy, gx] <= hi
    # Seeded episodes differ (jitter) but repeat exactly.
    sim = Simulation(world, sc, ROBOT, SimParams())
    a, _ = sim.reset(1)
    b, _ = sim.reset(2)
    c, _ = sim.reset(1)
    assert not np.array_equal(a.obstacles, b.obstacles) and np.array_equal(a.obstacles, c.obstacles)


def test_resolve_rules_and_overrides(tmp_path, office):
    w, sc = resolve_scenario("office", obstacles=10, speed=0.1, robot=ROBOT)
    assert {g.speed for g in sc.obstacles} == {0.1} and sc.name == "office_obstacles_10"
    w, sc = resolve_scenario("office", obstacles=7, speed=0.2, robot=ROBOT)  # no shipped file: random
    assert sc.start == "random" and sc.goal == "random" and sc.n_obstacles == 7 and sc.min_path_distance >= 10
    assert sc.obstacles[0].motion == "random" and sc.obstacles[0].speed == 0.2
    f = tmp_path / "mine.yaml"
    f.write_text("name: mine\nstart: [2.5, 7.0, 0.0]\ngoal: [17.0, 22.0]\nobstacles:\n  - {count: 2, speed: 0.4}\n")
    w, sc = resolve_scenario("office", scenario=str(f), robot=ROBOT)  # an explicit file wins
    assert sc.name == "mine" and sc.n_obstacles == 2
    w, sc = resolve_scenario("office", scenario="obstacles_5", robot=ROBOT)  # by name in the map's folder
    assert sc.name == "office_obstacles_5"
    more = sc.with_overrides(obstacles=8)
    assert more.n_obstacles == 8 and more.obstacles[-1].motion == "random"
    fewer = sc.with_overrides(obstacles=3)
    assert fewer.n_obstacles == 3 and len(fewer.obstacles) == 3
    with pytest.raises(ScenarioError, match="speed override"):
        sc.with_overrides(speed=-1.0)


def test_fixed_start_inside_inflation_is_snapped(office, tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("start: [2.5, 0.3, 1.0]\ngoal: [17.0, 22.0]\n")  # 0.15 m from the bottom wall's face
    sc = Scenario.load(f, office, ROBOT)
    assert sc.start[2] == 1.0 and sc.start[1] > 0.3
    sim = Simulation(office, sc, ROBOT, SimParams())
    obs, _ = sim.reset(0)
    assert sim.wall_clearance() >= ROBOT.radius
    assert math.hypot(obs.pose[0] - 2.5, obs.pose[1] - 0.3) < 0.25


BAD = [
    ("name: [1]\n", "key 'name'"),
    ("nme: x\n", "unknown key 'nme'"),
    ("start: [1, 2]\n", "key 'start'"),
    ("start: fixed\n", "key 'start'"),
    ("goal: [1, 2, 3]\n", "key 'goal'"),
    ("min_path_distance: -1\n", "key 'min_path_distance'"),
    ("obstacles: 5\n", "key 'obstacles'"),
    ("obstacles: [5]\n", r"obstacles\[0\] must be a mapping"),
    ("obstacles: [{speed: 0.3}]\n", "missing required key 'count'"),
    ("obstacles: [{count: 2.5}]\n", r"obstacles\[0\].count"),
    ("obstacles: [{count: -1}]\n", r"obstacles\[0\].count"),
    ("obstacles: [{count: 1, radius: [0.3, 0.2]}]\n", r"obstacles\[0\].radius"),
    ("obstacles: [{count: 1, radius: 0}]\n", r"obstacles\[0\].radius"),
    ("obstacles: [{count: 1, speed: -0.1}]\n", r"obstacles\[0\].speed"),
    ("obstacles: [{count: 1, motion: teleport}]\n", r"obstacles\[0\].motion"),
    ("obstacles: [{count: 1, motion: waypoints}]\n", r"obstacles\[0\].waypoints"),
    ("obstacles: [{count: 1, motion: waypoints, waypoints: [[1, 2]], mode: bounce}]\n", r"obstacles\[0\].mode"),
    ("obstacles: [{count: 1, waypoints: [[1, 2]]}]\n", "only allowed with motion: waypoints"),
    ("obstacles: [{count: 1, colour: red}]\n", r"unknown key 'obstacles\[0\].colour'"),
    ("obstacles: [{count: 1, trigger: {range: 0}}]\n", r"trigger.range"),
    ("obstacles: [{count: 1, trigger: {position: here, range: 1}}]\n", r"trigger.position"),
    ("obstacles: [{count: 1, trigger: {position: obstacle, range: 1, when: now}}]\n", "unknown key"),
    ("obstacles: [{count: 1, jitter: -1}]\n", r"jitter"),
    ("obstacles: [{count: 1, motion: waypoints, waypoints: [[1, 2]], phase: 1.0}]\n", r"obstacles\[0\].phase"),
    ("obstacles: [{count: 1, motion: waypoints, waypoints: [[1, 2]], phase: soon}]\n", r"obstacles\[0\].phase"),
    ("obstacles: [{count: 1, phase: random}]\n", "phase is only allowed with motion: waypoints"),
    # Against the map:
    ("start: [5.5, 8.0, 0]\n", "key 'start'.*inside a wall"),
    ("start: [30.0, 5.0, 0]\n", "key 'start'.*outside the map"),
    ("goal: [10.0, 11.0]\n", "key 'goal'.*inside a wall"),
    ("obstacles: [{count: 3000}]\n", "obstacles need .* free space of map 'office' holds at most"),
    ("obstacles: [{count: 1, motion: waypoints, waypoints: [[2.0, 5.5], [4.0, 6.0]]}]\n",
     r"obstacles\[0\].waypoints\[0\].*closer than the obstacle radius"),
    ("obstacles: [{count: 1, motion: waypoints, waypoints: [[3.0, 9.0], [3.0, 13.0], [1.0, 13.0], [1.0, 9.0]]}]\n",
     r"segment \[1.0, 13.0\] -> \[1.0, 9.0\] passes through a wall"),
    ("start: [2.5, 7.0, 0]\ngoal: [2.5, 7.2]\nmin_path_distance: 3\n", None),  # fixed pair: fine
    ("key: [unclosed\n", "not valid YAML"),
]


@pytest.mark.parametrize("text,match", BAD)
def test_bad_scenarios_give_one_line_errors_naming_file_and_key(text, match, tmp_path, office):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    if match is None:
        Scenario.load(f, office, ROBOT)
        return
    with pytest.raises(ScenarioError, match=match) as e:
        Scenario.load(f, office, ROBOT)
    msg = str(e.value)
    assert str(f) in msg and "\n" not in msg


def test_missing_file_unreachable_goal_and_tiny_map(tmp_path):
    world = box_world(4.0, 2.0)
    with pytest.raises(ScenarioError, match="scenario file not found"):
        Scenario.load(tmp_path / "none.yaml", world, ROBOT)
    occ = world.occupied.copy()
    occ[:, 40] = True  # split the box in two
    split = World(occupied=occ, resolution=0.05, origin=(0.0, 0.0))
    f = tmp_path / "s.yaml"
    f.write_text("start: [1.0, 1.0, 0]\ngoal: [3.0, 1.0]\n")
    with pytest.raises(ScenarioError, match="cannot be reached"):
        Scenario.load(f, split, ROBOT)
    f.write_text("obstacles: [{count: 30}]\n")
    with pytest.raises(ScenarioError, match="free space"):
        Scenario.load(f, world, ROBOT)
    f.write_text("min_path_distance: 50\n")
    sc = Scenario.load(f, world, ROBOT)
    with pytest.raises(ScenarioError, match="min_path_distance"):
        Simulation(world, sc, ROBOT, SimParams()).reset(0)
    assert issubclass(ScenarioError, ArenaError)


def test_a_random_scenario_error_names_the_option_and_the_map():
    # Issue 17: "<random>" was named as the source of a bad --obstacles count.
    from arena_sim.scenario import resolve_scenario
    with pytest.raises(ScenarioError) as e:
        resolve_scenario("empty", obstacles=9000, speed=0.2)
    assert str(e.value).startswith("--obstacles 9000 on map 'empty'") and "<random>" not in str(e.value)
