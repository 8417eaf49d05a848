"""Regenerate the shipped maps: ``python maps/generate.py``.

office: 25 m x 25 m at 0.05 m/cell; a cross of 3 m corridors and eight rooms with doors,
a few desks; start-goal paths of 20-30 m exist between opposite rooms.
empty: the same walled square with nothing inside.
"""
from pathlib import Path

import numpy as np

from arena_sim.world import World

RES = 0.05
SIZE = 25.0
WALL = 0.15
DOOR = 1.4


def _box(occ, x0, y0, x1, y1):
    """Mark the rectangle [x0, x1] x [y0, y1] (metres) occupied."""
    i0, i1 = int(round(x0 / RES)), int(round(x1 / RES))
    j0, j1 = int(round(y0 / RES)), int(round(y1 / RES))
    occ[max(j0, 0):max(j1, j0 + 1), max(i0, 0):max(i1, i0 + 1)] = True


def _clear(occ, x0, y0, x1, y1):
    i0, i1 = int(round(x0 / RES)), int(round(x1 / RES))
    j0, j1 = int(round(y0 / RES)), int(round(y1 / RES))
    occ[j0:j1, i0:i1] = False


def walled_square():
    n = int(round(SIZE / RES))
    occ = np.zeros((n, n), dtype=bool)
    _box(occ, 0, 0, SIZE, WALL)
    _box(occ, 0, SIZE - WALL, SIZE, SIZE)
    _box(occ, 0, 0, WALL, SIZE)
    _box(occ, SIZE - WALL, 0, SIZE, SIZE)
    return occ


def office():
    occ = walled_square()
    lo, hi = 11.0, 14.0  # corridor band, both axes
    # Corridor walls, cut later by doors.
    for c in (lo, hi):
        _box(occ, 0, c - WALL / 2, lo, c + WALL / 2)
        _box(occ, hi, c - WALL / 2, SIZE, c + WALL / 2)
        _box(occ, c - WALL / 2, 0, c + WALL / 2, lo)
        _box(occ, c - WALL / 2, hi, c + WALL / 2, SIZE)
    # Room dividers inside each quadrant (two rooms per quadrant).
    _box(occ, 5.5 - WALL / 2, 0, 5.5 + WALL / 2, lo)
    _box(occ, 19.5 - WALL / 2, hi, 19.5 + WALL / 2, SIZE)
    _box(occ, hi, 5.5 - WALL / 2, SIZE, 5.5 + WALL / 2)
    _box(occ, 0, 19.5 - WALL / 2, lo, 19.5 + WALL / 2)
    # Doors from rooms to the corridors.
    for x in (2.0, 8.0):  # bottom-left rooms -> horizontal corridor
        _clear(occ, x, lo - 0.3, x + DOOR, lo + 0.3)
    for x in (16.0, 21.5):  # top-right rooms -> horizontal corridor
        _clear(occ, x, hi - 0.3, x + DOOR, hi + 0.3)
    for y in (2.0, 8.0):  # bottom-right rooms -> vertical corridor
        _clear(occ, hi - 0.3, y, hi + 0.3, y + DOOR)
    for y in (16.0, 21.5):  # top-left rooms -> vertical corridor
        _clear(occ, lo - 0.3, y, lo + 0.3, y + DOOR)
    _clear(occ, 5.2, 4.0, 5.8, 4.0 + DOOR)  # door between the bottom-left rooms
    _clear(occ, 19.2, 19.0, 19.8, 19.0 + DOOR)  # door between the top-right rooms
    # Desks and cabinets.
    for x0, y0, x1, y1 in [(1.5, 5.0, 3.5, 6.0), (7.5, 4.5, 9.5, 5.5), (16.5, 2.0, 18.0, 3.0),
                           (21.0, 8.0, 23.5, 9.0), (2.0, 16.5, 3.0, 18.0), (7.0, 22.0, 9.0, 23.0),
                           (15.5, 18.5, 17.0, 20.5), (21.5, 17.0, 23.0, 18.0)]:
        _box(occ, x0, y0, x1, y1)
    return occ


def main():
    here = Path(__file__).resolve().parent
    World(occupied=office(), resolution=RES, origin=(0.0, 0.0), name="office").save(here / "office" / "map.yaml")
    World(occupied=walled_square(), resolution=RES, origin=(0.0, 0.0), name="empty").save(here / "empty" / "map.yaml")


if __name__ == "__main__":
    main()
