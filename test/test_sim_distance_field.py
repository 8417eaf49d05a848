"""The compiled distance transform equals scipy's exact EDT, on random grids and the maps."""
import numpy as np
import pytest
from scipy import ndimage

from arena_planners.drl.worlds import WorldParams, corridor_world, random_world
from arena_sim.distance_field import distance_transform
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
