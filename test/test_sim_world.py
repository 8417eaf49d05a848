"""Map loading (arena_sim/world.py): bad files, bad fields, non-square maps, row 0 = largest y."""
import numpy as np
import pytest
from PIL import Image

from arena_sim.errors import ArenaError, MapError
from arena_sim.lidar import scan
from arena_sim.world import World

GOOD = "image: m.pgm\nresolution: 0.1\norigin: [1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n"


def write_map(tmp_path, yaml_text=GOOD, pixels=None):
    if pixels is None:
        pixels = np.full((20, 30), 254, dtype=np.uint8)
    Image.fromarray(pixels, mode="L").save(tmp_path / "m.pgm")
    f = tmp_path / "map.yaml"
    f.write_text(yaml_text)
    return f


def test_non_square_map_row_zero_is_largest_y(tmp_path):
    px = np.full((20, 30), 254, dtype=np.uint8)  # 20 rows (y) x 30 columns (x)
    px[0, 0] = 0  # image top-left: the map's smallest x, largest y
    px[19, 29] = 0  # image bottom-right: largest x, smallest y
    w = World.from_yaml(write_map(tmp_path, pixels=px))
    assert w.shape == (20, 30) and w.width_m == pytest.approx(3.0) and w.height_m == pytest.approx(2.0)
    assert w.occupied[19, 0] and w.occupied[0, 29] and w.occupied.sum() == 2
    assert w.cell_to_world(np.array([0, 19])) == pytest.approx([1.05, 3.95])
    # A ray from the middle towards the top-left corner's cell hits its bottom face (y = 3.9).
    x, y = 1.05, 3.0
    r = scan(w, (x, y, 0.0), 360, 3.5)
    assert r[270] == pytest.approx(0.9, abs=1e-6)  # beam 270: +90 deg, straight up


def test_round_trip_save(tmp_path):
    occ = np.zeros((10, 16), dtype=bool)
    occ[2, 3] = occ[9, 15] = True
    World(occupied=occ, resolution=0.05, origin=(-1.0, 0.5)).save(tmp_path / "x" / "map.yaml")
    w = World.from_yaml(tmp_path / "x" / "map.yaml")
    assert np.array_equal(w.occupied, occ) and w.origin == (-1.0, 0.5) and w.name == "x"


@pytest.mark.parametrize("text,match", [
    ("image: m.pgm\nresolution: 0.1\n", "missing required key 'origin'"),
    ("resolution: 0.1\norigin: [0, 0, 0]\n", "missing required key 'image'"),
    (GOOD.replace("resolution: 0.1", "resolution: -0.1"), "'resolution'.*must be > 0"),
    (GOOD.replace("resolution: 0.1", "resolution: fine"), "'resolution'.*must be a number"),
    (GOOD.replace("[1.0, 2.0, 0.0]", "[1.0, 2.0]"), "'origin'"),
    (GOOD.replace("[1.0, 2.0, 0.0]", "[1.0, 2.0, 0.5]"), "only yaw 0"),
    (GOOD.replace("negate: 0", "negate: 2"), "'negate'"),
    (GOOD.replace("free_thresh: 0.25", "free_thresh: 0.9"), "free_thresh"),
    (GOOD + "mode: fancy\n", "'mode'"),
    (GOOD + "colour: blue\n", "unknown key 'colour'"),
    (GOOD.replace("image: m.pgm", "image: none.pgm"), "file .*none.pgm not found"),
    ("- just\n- a list\n", "expected a mapping"),
    ("image: [unclosed\n", "not valid YAML"),
])
def test_bad_map_yaml(tmp_path, text, match):
    f = write_map(tmp_path, text)
    with pytest.raises(MapError, match=match) as e:
        World.from_yaml(f)
    assert str(f) in str(e.value) and "\n" not in str(e.value)


def test_missing_yaml_corrupt_image_and_unknown_name(tmp_path):
    with pytest.raises(MapError, match="not found"):
        World.from_yaml(tmp_path / "nope.yaml")
    f = write_map(tmp_path)
    (tmp_path / "m.pgm").write_bytes(b"P5 garbage")
    with pytest.raises(MapError, match="cannot read map image"):
        World.from_yaml(f)
    with pytest.raises(MapError, match="no such shipped map"):
        World.from_name_or_path("atlantis")
    assert issubclass(MapError, ArenaError)


def test_shipped_maps():
    for name in ("office", "empty"):
        w = World.from_name_or_path(name)
        assert w.shape == (500, 500) and w.resolution == 0.05
        assert w.occupied[0].all() and w.occupied[-1].all()


def test_map_yaml_reads_an_exponent_resolution_as_a_number(tmp_path):
    w = World.from_yaml(write_map(tmp_path, GOOD.replace("resolution: 0.1", "resolution: 1e-1")))
    assert w.resolution == pytest.approx(0.1) and w.width_m == pytest.approx(3.0)


def test_sampling_from_cell_indices_draws_what_sampling_from_the_mask_draws():
    world = World.from_name_or_path("office")
    mask = world.distance >= 0.4
    a = world.sample_free(np.random.default_rng(5), mask, n=50)
    b = world.sample_cells(np.random.default_rng(5), np.flatnonzero(mask), n=50)
    np.testing.assert_array_equal(a, b)
    assert np.all(world.distance[tuple(world.world_to_cell(a)[:, ::-1].T)] >= 0.4)  # all inside the mask
    with pytest.raises(MapError, match="no free space"):
        world.sample_cells(np.random.default_rng(0), np.zeros(0, dtype=np.int64))
