"""Episode set-up: where the robot starts and where its goal is.

Free space for the robot is the set of cells whose distance-field value is at least the
robot radius plus one cell (so the true clearance of a cell centre is >= the radius).
Random starts and goals come from one connected component of it (the largest) and lie at
least ``min_path_distance`` apart *along the path* (geodesic distance on the 8-connected
grid, Dijkstra), not merely in a straight line. Masks, labels and graphs are cached per World.
"""
from __future__ import annotations

import math
import weakref

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from arena_sim.errors import ScenarioError
from arena_sim.world import World

_CACHE: "weakref.WeakKeyDictionary[World, dict]" = weakref.WeakKeyDictionary()
MAX_DRAWS = 20


def _cached(world: World, key, make):
    d = _CACHE.setdefault(world, {})
    if key not in d:
        d[key] = make()
    return d[key]


def free_mask(world: World, radius: float) -> np.ndarray:
    """(H, W) bool: cell centres a disc of ``radius`` [m] can occupy without touching a wall."""
    return _cached(world, ("free", radius), lambda: world.distance >= radius + world.resolution)


def robot_free_mask(world: World, radius: float) -> np.ndarray:
    return free_mask(world, radius)


def robot_free_labels(world: World, radius: float) -> np.ndarray:
    """8-connected component labels of ``free_mask`` (0 = not free)."""
    return _cached(world, ("labels", radius),
                   lambda: ndimage.label(free_mask(world, radius), structure=np.ones((3, 3), dtype=int))[0])


def largest_component(world: World, radius: float) -> np.ndarray:
    """(H, W) bool mask of the largest connected component of ``free_mask``."""
    def make():
        labels = robot_free_labels(world, radius)
        if labels.max() == 0:
            return np.zeros(labels.shape, dtype=bool)
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        return labels == int(np.argmax(sizes))
    return _cached(world, ("largest", radius), make)


def largest_component_cells(world: World, radius: float) -> np.ndarray:
    """Flat indices (``np.flatnonzero``) of ``largest_component``: sampling from them skips a
    whole-grid scan per draw."""
    def make():
        cells = np.flatnonzero(largest_component(world, radius).ravel())
        cells.setflags(write=False)  # shared by every caller
        return cells
    return _cached(world, ("largest_cells", radius), make)


# The 8 grid steps; a diagonal one needs both cells beside it free (no corner cutting).
_STEPS = tuple((dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx)


def _free_graph(mask: np.ndarray, res: float):
    """The 8-connected graph of the ``mask`` cells as a CSR matrix (edge weights: ``res``
    straight, ``res * sqrt(2)`` diagonal), and the (H, W) node index of each cell (-1: none)."""
    h, w = mask.shape
    pad = np.zeros((h + 2, w + 2), dtype=bool)  # a border of walls: no bounds checks
    pad[1:-1, 1:-1] = mask
    node = np.full(pad.shape, -1, dtype=np.int32)
    ys, xs = np.nonzero(pad)
    node[ys, xs] = np.arange(len(ys), dtype=np.int32)
    neighbours = np.empty((len(ys), len(_STEPS)), dtype=np.int32)
    weights = np.empty(len(_STEPS))
    for k, (dy, dx) in enumerate(_STEPS):
        nb = node[ys + dy, xs + dx]
        if dy and dx:
            nb = np.where(pad[ys, xs + dx] & pad[ys + dy, xs], nb, -1)
        neighbours[:, k] = nb
        weights[k] = res * math.sqrt(2.0) if dy and dx else res
    ok = neighbours >= 0
    indptr = np.concatenate([[0], np.cumsum(ok.sum(axis=1))])
    graph = csr_array((np.broadcast_to(weights, ok.shape)[ok], neighbours[ok], indptr), shape=(len(ys), len(ys)))
    return graph, node[1:-1, 1:-1]


def geodesic_distance(world: World, mask: np.ndarray, xy) -> np.ndarray:
    """(H, W) path length [m] from point ``xy`` through ``mask`` cells (inf where unreachable):
    Dijkstra (scipy.sparse.csgraph) on the 8-connected graph of the mask's cells, without
    corner cutting. The graph is cached per world and mask."""
    ix, iy = (int(v) for v in world.world_to_cell(np.asarray(xy, dtype=float)))
    if not (0 <= ix < mask.shape[1] and 0 <= iy < mask.shape[0]) or not mask[iy, ix]:
        ix, iy = (int(v) for v in world.world_to_cell(world.nearest_free(xy, mask)))
    mask = np.asarray(mask, dtype=bool)
    graph, node = _cached(world, ("graph", mask.shape, np.packbits(mask).tobytes()),
                          lambda: _free_graph(mask, float(world.resolution)))
    source = int(node[iy, ix])
    if source < 0:  # nearest_free returns a mask cell's centre: cannot happen
        raise ValueError(f"geodesic_distance: start cell ({ix}, {iy}) is not in the mask")
    dist = np.full(mask.shape, np.inf)
    dist[mask] = dijkstra(graph, directed=True, indices=source)
    return dist


def draw_start_goal(world: World, scenario, radius: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Start (x, y, theta) and goal (x, y) of one episode; fixed ones pass through.

    Random ones come from the largest component of the robot's free space, at a path
    distance >= ``scenario.min_path_distance`` from the other end. Raises ``ScenarioError``
    when no such pair exists.
    """
    src = scenario.source or scenario.name
    comp = largest_component(world, radius)
    if not comp.any():
        raise ScenarioError(f"{src}: map '{world.name}' has no free space for a robot of radius {radius} m")
    mpd = scenario.min_path_distance
    fixed_start = scenario.start != "random"
    fixed_goal = scenario.goal != "random"
    if fixed_start and fixed_goal:
        return np.array(scenario.start, dtype=float), np.array(scenario.goal, dtype=float)
    if fixed_start or fixed_goal:
        anchor = np.array(scenario.start[:2] if fixed_start else scenario.goal, dtype=float)
        labels = robot_free_labels(world, radius)
        cell = world.world_to_cell(world.nearest_free(anchor, free_mask(world, radius)))
        mask = labels == labels[cell[1], cell[0]]
        far = geodesic_distance(world, mask, anchor) >= mpd
        far &= mask
        if not far.any():
            raise ScenarioError(f"{src}: key 'min_path_distance': no free point lies {mpd} m along the path "
                                f"from {anchor.tolist()} on map '{world.name}'")
        other = world.sample_free(rng, far)[0]
        theta = float(rng.uniform(-math.pi, math.pi))
        if fixed_start:
            return np.array(scenario.start, dtype=float), other
        return np.array([other[0], other[1], theta]), anchor
    for _ in range(MAX_DRAWS):
        start = world.sample_free(rng, comp)[0]
        far = (geodesic_distance(world, comp, start) >= mpd) & comp
        if far.any():
            goal = world.sample_free(rng, far)[0]
            theta = float(rng.uniform(-math.pi, math.pi))
            return np.array([start[0], start[1], theta]), goal
    raise ScenarioError(f"{src}: key 'min_path_distance': found no start and goal {mpd} m apart along the path "
                        f"on map '{world.name}' in {MAX_DRAWS} draws")
