"""The compiled distance transform equals scipy's exact EDT, on random grids and the maps; the
world's clearance field is that transform turned into metres to the cell boundary or grid edge."""
import numpy as np
import pytest
from scipy import ndimage

from arena_planners.training.worlds import WorldParams, corridor_world, random_world
from arena_sim.distance_field import distance_transform, wall_clearance
from arena_sim.world import World


def test_equals_scipy_on_random_grids_of_every_shape_and_density():
    rng = np.random.default_rng(0)
    for _ in range(300):
        h, w = rng.integers(1, 50, size=2)
        occ = rng.random((h, w)) < rng.choice([0.001, 0.02, 0.2, 0.6, 0.95])
        if not occ.any():
            occ[rng.integers(h), rng.integers(w)] = True
        np.testing.assert_array_equal(distance_transform(occ), ndimage.distance_transform_edt(~occ))


def test_equals_scipy_on_the_maps_and_training_worlds():
    grids = [World.from_name_or_path(m).occupied for m in ("office", "empty")]
    grids += [random_world(WorldParams(), np.random.default_rng(s), boxes=3).occupied for s in range(3)]
    grids += [corridor_world(WorldParams(corridor_probability=1.0), np.random.default_rng(s), boxes=3)[0].occupied
              for s in range(3)]
    for occ in grids:
        np.testing.assert_array_equal(distance_transform(occ), ndimage.distance_transform_edt(~occ))


def test_hand_made_distances_and_the_empty_grid():
    occ = np.zeros((5, 7), dtype=bool)
    occ[0, 0] = True
    d = distance_transform(occ)
    assert d[0, 0] == 0 and d[0, 6] == 6 and d[4, 0] == 4 and d[3, 4] == 5  # 3-4-5
    assert distance_transform(np.ones((3, 3), dtype=bool)).max() == 0
    with pytest.raises(ValueError, match="occupied cell"):
        distance_transform(np.zeros((4, 4), dtype=bool))


def _clearance_reference(occ, res):
    """World.distance as numpy whole-grid passes: centre distance less half a cell, then the edge."""
    d = np.maximum(distance_transform(occ) * res - 0.5 * res, 0.0) if occ.any() else np.full(occ.shape, np.inf)
    h, w = occ.shape
    bx = np.minimum(np.arange(w) + 0.5, w - np.arange(w) - 0.5) * res
    by = np.minimum(np.arange(h) + 0.5, h - np.arange(h) - 0.5) * res
    return np.minimum(d, np.minimum(by[:, None], bx[None, :]))


def test_wall_clearance_is_the_transform_in_metres_with_the_grid_edge_as_a_wall():
    rng = np.random.default_rng(1)
    grids = [rng.random(tuple(rng.integers(1, 40, size=2))) < rng.choice([0.0, 0.01, 0.3]) for _ in range(100)]
    grids.append(random_world(WorldParams(), rng, boxes=3).occupied)
    for occ in grids:
        for res in (0.05, 0.1, 0.037):
            np.testing.assert_array_equal(wall_clearance(occ, res), _clearance_reference(occ, res))
    free = wall_clearance(np.zeros((3, 5), dtype=bool), 0.1)  # no wall: the grid edge alone
    np.testing.assert_allclose(free[1], [0.05, 0.15, 0.15, 0.15, 0.05])
    wall = np.zeros((1, 9), dtype=bool)
    wall[0, 0] = True
    assert wall_clearance(wall, 1.0)[0, 0] == 0.0  # an occupied cell
