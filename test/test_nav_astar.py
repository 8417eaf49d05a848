"""A* global planner: optimality against a brute-force shortest path, smoothing, the scan
obstacle layer, snapping, errors and parameters."""
import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from arena_planners.astar import AStarParams, AStarPlanner, astar_grid, segment_free
from arena_sim.errors import ConfigError, PlanningError
from arena_sim.params import from_mapping
from arena_sim.types import RobotParams
from arena_sim.world import World

RES = 0.05
ROBOT = RobotParams()  # the Burger: radius 0.113 m


def octile_graph(blocked):
    """The 8-connected octile graph without corner cutting, as a sparse matrix (brute force)."""
    h, w = blocked.shape
    rows, cols, cost = [], [], []
    for y in range(h):
        for x in range(w):
            if blocked[y, x]:
                continue
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    nx, ny = x + dx, y + dy
                    if (dx, dy) == (0, 0) or not (0 <= nx < w and 0 <= ny < h) or blocked[ny, nx]:
                        continue
                    if dx and dy and (blocked[y, nx] or blocked[ny, x]):
                        continue
                    rows.append(y * w + x)
                    cols.append(ny * w + nx)
                    cost.append(math.sqrt(2.0) if dx and dy else 1.0)
    return coo_matrix((cost, (rows, cols)), shape=(h * w, h * w)).tocsr()


def check_grid_path(blocked, cells):
    """Consecutive 8-neighbours, all free, no corner cut; returns the summed octile cost."""
    total = 0.0
    for (x0, y0), (x1, y1) in zip(cells[:-1], cells[1:]):
        dx, dy = x1 - x0, y1 - y0
        assert max(abs(dx), abs(dy)) == 1
        assert not blocked[y1, x1]
        if dx and dy:
            assert not blocked[y0, x1] and not blocked[y1, x0], "corner cut"
        total += math.sqrt(2.0) if dx and dy else 1.0
    assert not blocked[cells[0][1], cells[0][0]]
    return total


@pytest.mark.parametrize("jump_points", [False, True])
@pytest.mark.parametrize("seed", range(16))
def test_astar_cost_equals_brute_force_shortest_path(seed, jump_points):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(6, 24, size=2)
    blocked = rng.random((h, w)) < [0.1, 0.2, 0.3, 0.4][seed % 4]
    graph = octile_graph(blocked)
    free = np.argwhere(~blocked)  # (iy, ix)
    pairs = rng.choice(len(free), size=(6, 2))
    dist = dijkstra(graph, indices=[int(free[a][0] * w + free[a][1]) for a, _ in pairs])
    for k, (a, b) in enumerate(pairs):
        s = (int(free[a][1]), int(free[a][0]))
        g = (int(free[b][1]), int(free[b][0]))
        best = dist[k, g[1] * w + g[0]]
        if np.isinf(best):
            with pytest.raises(PlanningError, match="unreachable"):
                astar_grid(blocked, s, g, jump_points)
            continue
        cells, cost = astar_grid(blocked, s, g, jump_points)
        assert tuple(cells[0]) == s and tuple(cells[-1]) == g
        assert check_grid_path(blocked, cells) == pytest.approx(cost, abs=1e-9)
        assert cost == pytest.approx(best, abs=1e-6)


@pytest.mark.parametrize("jump_points", [False, True])
def test_astar_open_grid_diagonal_is_the_octile_distance(jump_points):
    blocked = np.zeros((300, 200), dtype=bool)
    cells, cost = astar_grid(blocked, (0, 0), (199, 299), jump_points)
    assert cost == pytest.approx(100 + 199 * math.sqrt(2.0), abs=1e-6)
    assert len(cells) == 300  # one cell per step along the longer axis
    assert check_grid_path(blocked, cells) == pytest.approx(cost, abs=1e-9)


def test_segment_check_is_conservative_at_cell_corners():
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[2, 3] = True  # cell (ix 3, iy 2)
    assert segment_free(blocked, (0.5, 0.5), (4.5, 0.5))  # a row below it
    assert not segment_free(blocked, (0.5, 2.5), (4.5, 2.5))  # through it
    # Diagonal through the corner point (3, 3) of the blocked cell: touching counts.
    assert not segment_free(blocked, (2.5, 2.5), (3.5, 3.5))
    assert not segment_free(blocked, (1.5, 1.5), (4.5, 4.5))
    assert segment_free(blocked, (1.5, 2.5), (2.5, 3.5))  # the parallel diagonal beside it
    # Clipping the cell's corner by a hair.
    assert not segment_free(blocked, (2.5, 1.5), (3.02, 2.02))
    assert segment_free(blocked, (2.5, 1.5), (2.98, 2.98))  # stays in column 2
    assert not segment_free(blocked, (-0.5, 0.5), (1.5, 0.5))  # leaves the grid


def room_world(shape=(120, 160), walls=()):
    """A free grid with the given occupied (iy0, iy1, ix0, ix1) blocks."""
    occ = np.zeros(shape, dtype=bool)
    for y0, y1, x0, x1 in walls:
        occ[y0:y1, x0:x1] = True
    return World(occupied=occ, resolution=RES, origin=(0.0, 0.0), name="test")


def cells_of_segment_samples(a, b, step=0.01):
    n = max(2, int(np.linalg.norm(b - a) / step) + 2)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return np.floor(a + t * (b - a)).astype(int)


def assert_path_out_of_inflation(grid, path_m, world, skip_first=False, skip_last=False):
    pts = (path_m - np.asarray(world.origin)) / world.resolution
    segs = list(zip(pts[:-1], pts[1:]))
    if skip_first:
        segs = segs[1:]
    if skip_last:
        segs = segs[:-1]
    for a, b in segs:
        c = cells_of_segment_samples(a, b)
        assert not grid[c[:, 1], c[:, 0]].any(), f"segment {a}-{b} crosses an inflated cell"


def path_length(path):
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def cluttered_world(seed):
    rng = np.random.default_rng(seed)
    occ = np.zeros((160, 200), dtype=bool)
    for _ in range(10):
        x, y = rng.integers(0, 200), rng.integers(0, 160)
        occ[y:y + rng.integers(3, 25), x:x + rng.integers(3, 25)] = True
    occ[:20, :20] = occ[-20:, -20:] = False
    return World(occupied=occ, resolution=RES, origin=(-2.0, 1.0), name=f"clutter{seed}")


@pytest.mark.parametrize("seed", range(6))
def test_smoothing_never_crosses_inflated_cells_and_never_lengthens(seed):
    world = cluttered_world(seed)
    start, goal = np.array([-1.5, 1.5]), np.array([-2.0 + 9.5, 1.0 + 7.5])
    smooth = AStarPlanner(ROBOT, AStarParams(smoothing=True))
    raw = AStarPlanner(ROBOT, AStarParams(smoothing=False))
    p_raw = raw.plan(world, start, goal)
    p_smooth = smooth.plan(world, start, goal)
    grid = smooth.blocked_grid(world)
    for p in (p_raw, p_smooth):
        assert np.array_equal(p[0], start) and np.array_equal(p[-1], goal)
        assert_path_out_of_inflation(grid, p, world)
    assert len(p_smooth) < len(p_raw)
    assert path_length(p_smooth) <= path_length(p_raw) + 1e-9


def test_inflation_is_robot_radius_plus_margin():
    world = room_world(walls=[(0, 120, 80, 82)])  # a wall across the map at x = 4.0..4.1 m
    planner = AStarPlanner(ROBOT, AStarParams(inflation_margin=0.1))
    grid = planner.blocked_grid(world)
    centres_x = (np.arange(160) + 0.5) * RES
    row = grid[60].astype(bool)
    # Cells with a centre nearer than robot radius + 0.1 m to the wall are blocked, others free.
    inflation = ROBOT.radius + 0.1
    assert planner.inflation_radius == pytest.approx(inflation)
    gap = np.minimum(np.abs(centres_x - 4.0), np.abs(centres_x - 4.1))
    inside_wall = (centres_x > 4.0) & (centres_x < 4.1)
    assert row[inside_wall].all()
    assert row[(gap < inflation - 0.026) & ~inside_wall].all()
    border = inflation + 0.05  # the room's own walls
    assert not row[(gap > inflation + 0.026) & ~inside_wall & (centres_x > border) & (centres_x < 8.0 - border)].any()
    with pytest.raises(PlanningError, match="unreachable"):
        planner.plan(world, (1.0, 3.0), (7.0, 3.0))


def test_scan_layer_routes_around_a_blocking_point():
    world = room_world()  # 8 m x 6 m, empty
    planner = AStarPlanner(ROBOT, AStarParams())
    start, goal = (1.0, 3.0), (7.0, 3.0)
    free_path = planner.plan(world, start, goal)
    assert len(free_path) == 2  # a straight line in an empty room
    blocker = np.stack([np.full(5, 4.0), np.linspace(2.8, 3.2, 5)], axis=1)  # scan hits across the straight line
    path = planner.plan(world, start, goal, scan_points=blocker)
    grid = planner.blocked_grid(world, blocker)
    assert_path_out_of_inflation(grid, path, world)
    # The detour keeps the inflation radius (minus half a cell of grid rounding) from every hit.
    dense = np.vstack([a + np.linspace(0, 1, 200)[:, None] * (b - a) for a, b in zip(path[:-1], path[1:])])
    d = np.min(np.linalg.norm(dense[:, None, :] - blocker[None], axis=2))
    assert d >= planner.inflation_radius - RES
    assert path_length(path) > path_length(free_path) + 0.05
    # The static cache is untouched by the scan layer, and the layer can be switched off.
    assert not planner.blocked_grid(world)[60, 80]
    off = AStarPlanner(ROBOT, AStarParams(obstacle_layer=False))
    assert len(off.plan(world, start, goal, scan_points=blocker)) == 2
    # Non-finite hits are ignored.
    assert len(planner.plan(world, start, goal, scan_points=np.array([[np.inf, np.nan]]))) == 2


def test_scan_layer_closing_the_only_corridor_makes_the_goal_unreachable():
    # A wall at x = 4 m with one door at y = 2.5..3.5 m; scan hits fill the door.
    world = room_world(walls=[(0, 50, 80, 82), (70, 120, 80, 82)])
    planner = AStarPlanner(ROBOT, AStarParams())
    assert planner.plan(world, (1.0, 3.0), (7.0, 3.0)) is not None
    hits = np.stack([np.full(11, 4.05), np.linspace(2.5, 3.5, 11)], axis=1)
    with pytest.raises(PlanningError, match="unreachable"):
        planner.plan(world, (1.0, 3.0), (7.0, 3.0), scan_points=hits)


def test_start_inside_inflation_is_snapped():
    world = room_world(walls=[(0, 90, 80, 82)])  # wall at x = 4.0..4.1 m, the way around at the top
    planner = AStarPlanner(ROBOT, AStarParams())
    start = np.array([3.95, 1.0])  # 0.05 m from the wall: inside the inflation (radius + 0.15 m)
    assert 4.0 - start[0] < planner.inflation_radius
    goal = np.array([6.0, 1.0])
    path = planner.plan(world, start, goal)
    grid = planner.blocked_grid(world)
    assert np.array_equal(path[0], start) and np.array_equal(path[-1], goal)
    snapped = path[1]
    ix, iy = world.world_to_cell(snapped)
    assert not grid[iy, ix]
    assert np.allclose(snapped, world.cell_to_world([ix, iy]))  # a free cell's centre
    assert np.linalg.norm(snapped - start) <= planner.params.snap_distance
    assert snapped[0] < 4.0 - ROBOT.radius  # snapped away from the wall on the robot's side
    assert_path_out_of_inflation(grid, path, world, skip_first=True)


def test_start_deeper_than_snap_distance_is_an_error():
    world = room_world(walls=[(0, 120, 60, 100)])  # a 2 m thick wall
    planner = AStarPlanner(ROBOT, AStarParams(snap_distance=0.5))
    with pytest.raises(PlanningError, match="start .* no free cell within snap_distance 0.50 m"):
        planner.plan(world, (4.0, 3.0), (0.5, 3.0))


def test_goal_inside_inflation_snapped_or_error():
    world = room_world(walls=[(0, 120, 80, 82)])
    goal = np.array([3.8, 3.0])  # 0.2 m from the wall
    path = AStarPlanner(ROBOT, AStarParams()).plan(world, (1.0, 3.0), goal)
    assert np.array_equal(path[-1], goal)
    assert np.linalg.norm(path[-2] - goal) <= 1.0
    with pytest.raises(PlanningError, match="goal .* inside the inflated obstacles .* snap_goal is off"):
        AStarPlanner(ROBOT, AStarParams(snap_goal=False)).plan(world, (1.0, 3.0), goal)


def test_unreachable_and_outside_goals_raise_clear_errors():
    # A closed room in the top-right corner.
    world = room_world(walls=[(80, 82, 110, 160), (80, 120, 110, 112)])
    planner = AStarPlanner(ROBOT, AStarParams())
    with pytest.raises(PlanningError, match=r"goal \(7.00, 5.00\) is unreachable from start \(1.00, 1.00\)"):
        planner.plan(world, (1.0, 1.0), (7.0, 5.0))
    with pytest.raises(PlanningError, match="outside map 'test'"):
        planner.plan(world, (1.0, 1.0), (9.0, 1.0))
    with pytest.raises(PlanningError, match="finite"):
        planner.plan(world, (np.nan, 1.0), (2.0, 1.0))


def test_start_and_goal_in_one_cell():
    world = room_world()
    path = AStarPlanner(ROBOT, AStarParams()).plan(world, (2.01, 2.01), (2.04, 2.02))
    assert path.shape == (2, 2)
    assert np.array_equal(path[0], [2.01, 2.01]) and np.array_equal(path[-1], [2.04, 2.02])


def test_office_plan_between_opposite_rooms():
    world = World.from_name_or_path("office")
    planner = AStarPlanner(RobotParams.load(), AStarParams.load())
    path = planner.plan(world, (1.5, 1.5), (23.5, 23.5))
    assert_path_out_of_inflation(planner.blocked_grid(world), path, world)
    assert path_length(path) > np.linalg.norm([22.0, 22.0])
    assert planner.blocked_grid(world) is planner.blocked_grid(world)  # cached per world


def test_global_planner_params_file_and_bad_values(tmp_path):
    p = AStarParams.load()
    assert p.smoothing and p.obstacle_layer and p.jump_points and p.inflation_margin == pytest.approx(0.15)
    for bad, match in [({"inflation_margin": -0.1}, "inflation_margin.*out of range"),
                       ({"smoothing": "yes"}, "smoothing.*must be of type bool"),
                       ({"snap_distance": 50.0}, "snap_distance.*out of range"),
                       ({"inflation": 0.1}, "unknown key 'inflation'")]:
        with pytest.raises(ConfigError, match=match):
            from_mapping(AStarParams, bad, "global_planner.yaml")
    f = tmp_path / "gp.yaml"
    f.write_text("global_planner:\n  ros__parameters:\n    inflation_margin: fast\n")
    with pytest.raises(ConfigError, match=f"{f}.*inflation_margin"):
        AStarParams.load(f)
