"""The static world: a map_server map as an occupancy grid plus a distance field.

Grid convention: ``occupied[iy, ix]`` with ``iy = 0`` at the map's smallest y (the
OccupancyGrid data order); the image's row 0 is the map's largest y, so rows are flipped on
load. Cell (ix, iy) has its centre at ``origin + (ix + 0.5, iy + 0.5) * resolution``.
Unknown cells count as occupied; everything outside the grid is occupied.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from arena_sim.distance_field import wall_clearance
from arena_sim.errors import MapError
from arena_sim.params import MAPS_DIR, YamlLoader

MAP_KEYS = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"}
REQUIRED_MAP_KEYS = ("image", "resolution", "origin")


@dataclass(frozen=True, eq=False)
class World:
    occupied: np.ndarray  # (H, W) bool, True = occupied or unknown
    resolution: float  # m / cell
    origin: tuple[float, float]  # world position of cell (0, 0)'s lower-left corner
    name: str = "world"
    source: str = ""
    distance: np.ndarray = field(init=False, repr=False)  # (H, W) float64, m to nearest occupied

    def __post_init__(self):
        occ = np.ascontiguousarray(self.occupied, dtype=bool)
        object.__setattr__(self, "occupied", occ)
        # Distance from each free cell centre to the nearest occupied cell centre, minus half a
        # cell so it approximates the distance to the occupied cell's boundary; the grid border
        # counts as occupied (outside is a wall).
        d = wall_clearance(occ, self.resolution)
        d.setflags(write=False)
        object.__setattr__(self, "distance", d)

    # --- geometry -------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape

    @property
    def width_m(self) -> float:
        return self.occupied.shape[1] * self.resolution

    @property
    def height_m(self) -> float:
        return self.occupied.shape[0] * self.resolution

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) metres -> (..., 2) integer (ix, iy); may lie outside the grid."""
        xy = np.asarray(xy, dtype=float)
        return np.floor((xy - np.asarray(self.origin)) / self.resolution).astype(np.int64)

    def cell_to_world(self, cells: np.ndarray) -> np.ndarray:
        """(..., 2) integer (ix, iy) -> (..., 2) cell centres in metres."""
        return (np.asarray(cells, dtype=float) + 0.5) * self.resolution + np.asarray(self.origin)

    def in_bounds(self, cells: np.ndarray) -> np.ndarray:
        cells = np.asarray(cells)
        h, w = self.occupied.shape
        return (cells[..., 0] >= 0) & (cells[..., 0] < w) & (cells[..., 1] >= 0) & (cells[..., 1] < h)

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Distance field at (..., 2) points (nearest cell); 0 outside the grid."""
        cells = self.world_to_cell(xy)
        ok = self.in_bounds(cells)
        h, w = self.occupied.shape
        ix = np.clip(cells[..., 0], 0, w - 1)
        iy = np.clip(cells[..., 1], 0, h - 1)
        return np.where(ok, self.distance[iy, ix], 0.0)

    def inflated(self, radius: float) -> np.ndarray:
        """(H, W) bool: cells whose centre is closer than ``radius`` to an obstacle."""
        return self.distance < radius

    def nearest_free(self, xy: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Centre of the cell of ``mask`` nearest to point ``xy`` (snap a start into free space)."""
        cells = np.argwhere(mask)  # (iy, ix)
        if cells.size == 0:
            raise MapError(f"{self.source or self.name}: no free space for the robot")
        centres = self.cell_to_world(cells[:, ::-1])
        i = int(np.argmin(np.sum((centres - np.asarray(xy, dtype=float)) ** 2, axis=1)))
        return centres[i]

    def sample_free(self, rng: np.random.Generator, mask: np.ndarray, n: int = 1) -> np.ndarray:
        """``n`` cell centres drawn uniformly from ``mask``, as (n, 2) metres."""
        return self.sample_cells(rng, np.flatnonzero(mask.ravel()), n)

    def sample_cells(self, rng: np.random.Generator, cells: np.ndarray, n: int = 1) -> np.ndarray:
        """``n`` centres drawn uniformly from flat cell indices ``cells`` (``np.flatnonzero`` of a
        mask; the same draws as ``sample_free`` on that mask), as (n, 2) metres."""
        if cells.size == 0:
            raise MapError(f"{self.source or self.name}: no free space to sample from")
        return self.flat_cells_to_world(cells[rng.integers(0, cells.size, size=n)])

    def flat_cells_to_world(self, cells: np.ndarray) -> np.ndarray:
        """(n,) flat cell indices (row-major, ``np.flatnonzero`` of a grid mask) -> (n, 2) centres in metres."""
        iy, ix = np.divmod(np.asarray(cells), self.occupied.shape[1])
        return self.cell_to_world(np.stack([ix, iy], axis=1))

    # --- map_server I/O -------------------------------------------------------------
    @classmethod
    def from_yaml(cls, path: str | Path) -> "World":
        """Load a map_server map (YAML + image). Raises ``MapError`` naming file and field."""
        path = Path(path)
        if not path.is_file():
            raise MapError(f"{path}: map YAML not found")
        try:
            meta = yaml.load(path.read_text(encoding="utf-8"), Loader=YamlLoader)
        except (yaml.YAMLError, UnicodeDecodeError) as e:
            raise MapError(f"{path}: not valid YAML: {getattr(e, 'problem', e)}") from None
        if not isinstance(meta, dict):
            raise MapError(f"{path}: expected a mapping with keys {', '.join(REQUIRED_MAP_KEYS)}")
        unknown = sorted(set(meta) - MAP_KEYS)
        if unknown:
            raise MapError(f"{path}: unknown key '{unknown[0]}' (allowed: {', '.join(sorted(MAP_KEYS))})")
        for key in REQUIRED_MAP_KEYS:
            if key not in meta:
                raise MapError(f"{path}: missing required key '{key}'")
        res = _number(path, meta, "resolution")
        if not res > 0:
            raise MapError(f"{path}: key 'resolution' = {res} must be > 0")
        origin = meta["origin"]
        if not (isinstance(origin, list) and len(origin) == 3 and all(_is_num(v) for v in origin)):
            raise MapError(f"{path}: key 'origin' = {origin!r} must be a list [x, y, yaw] of numbers")
        if abs(float(origin[2])) > 1e-9:
            raise MapError(f"{path}: key 'origin' has yaw {origin[2]}; only yaw 0 is supported")
        negate = meta.get("negate", 0)
        if negate not in (0, 1, True, False):
            raise MapError(f"{path}: key 'negate' = {negate!r} must be 0 or 1")
        occ_t = _number(path, meta, "occupied_thresh", 0.65)
        free_t = _number(path, meta, "free_thresh", 0.25)
        if not (0.0 <= free_t <= occ_t <= 1.0):
            raise MapError(f"{path}: need 0 <= free_thresh ({free_t}) <= occupied_thresh ({occ_t}) <= 1")
        mode = meta.get("mode", "trinary")
        if mode not in ("trinary", "scale", "raw"):
            raise MapError(f"{path}: key 'mode' = {mode!r} must be one of trinary, scale, raw")
        image = meta["image"]
        if not isinstance(image, str) or not image:
            raise MapError(f"{path}: key 'image' must be a file name")
        img_path = (path.parent / image) if not Path(image).is_absolute() else Path(image)
        if not img_path.is_file():
            raise MapError(f"{path}: key 'image': file {img_path} not found")
        try:
            with Image.open(img_path) as im:
                im.load()
                pixels = np.asarray(im.convert("L") if im.mode not in ("L", "I", "I;16") else im, dtype=np.float64)
        except (UnidentifiedImageError, OSError, ValueError) as e:
            raise MapError(f"{img_path}: cannot read map image: {e}") from None
        if pixels.ndim != 2 or pixels.shape[0] < 2 or pixels.shape[1] < 2:
            raise MapError(f"{img_path}: map image must be 2-D and at least 2 x 2 pixels")
        if mode == "raw":
            occupied = ~((pixels >= 0) & (pixels < 100 * free_t + 1e-9))
        else:
            p = pixels / 255.0
            occ = p if negate else 1.0 - p
            occupied = ~(occ < free_t)  # occupied and unknown both block
        occupied = occupied[::-1, :]  # image row 0 is the largest y
        name = path.parent.name if path.name == "map.yaml" else path.stem
        return cls(occupied=occupied, resolution=float(res), origin=(float(origin[0]), float(origin[1])),
                   name=name, source=str(path))

    @classmethod
    def from_name_or_path(cls, map_arg: str | Path) -> "World":
        """A shipped map's name (``office``) or the path of any map_server YAML."""
        p = Path(map_arg)
        if p.suffix in (".yaml", ".yml") or p.exists():
            return cls.from_yaml(p)
        shipped = MAPS_DIR / str(map_arg) / "map.yaml"
        if not shipped.is_file():
            names = ", ".join(shipped_maps())
            raise MapError(f"map '{map_arg}': no such shipped map ({names}) and no such file")
        return cls.from_yaml(shipped)

    def save(self, yaml_path: str | Path) -> None:
        """Write as map_server YAML + PGM (trinary, 0 = occupied, 254 = free)."""
        yaml_path = Path(yaml_path)
        yaml_path.parent.mkdir(parents=True, exist_ok=True)
        img = np.where(self.occupied[::-1, :], 0, 254).astype(np.uint8)
        pgm = yaml_path.with_suffix(".pgm")
        Image.fromarray(img, mode="L").save(pgm)
        meta = {"image": pgm.name, "resolution": self.resolution, "origin": [self.origin[0], self.origin[1], 0.0],
                "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.25, "mode": "trinary"}
        yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")


def shipped_maps() -> list[str]:
    return sorted(p.parent.name for p in MAPS_DIR.glob("*/map.yaml"))


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(path: Path, meta: dict, key: str, default: float | None = None) -> float:
    v = meta.get(key, default)
    if not _is_num(v):
        raise MapError(f"{path}: key '{key}' = {v!r} must be a number")
    return float(v)
