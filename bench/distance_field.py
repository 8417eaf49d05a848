"""Distance field of an occupancy grid: arena_sim.distance_field vs scipy's exact EDT.

A training run builds a new world (and its distance field, which the lidar and the collision
checks read) every episode. Both compute the same exact field (checked here); times are medians
over repeats in the same process, on a 12 m training world (240 x 240 cells) and the office
map (500 x 500). Last line: ``RESULT distance_field_speedup=<x>`` (training world).

    .venv/bin/python bench/distance_field.py [--repeats 200]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy import ndimage

from arena_planners.training.worlds import WorldParams, random_world
from arena_sim.distance_field import distance_transform
from arena_sim.world import World


def median_ms(fn, repeats: int) -> float:
    fn()  # compile / warm caches
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    grids = {"training world 240x240": random_world(WorldParams(), np.random.default_rng(0), boxes=3).occupied,
             "office 500x500": World.from_name_or_path("office").occupied}
    speedup = None
    for name, occ in grids.items():
        assert np.array_equal(distance_transform(occ), ndimage.distance_transform_edt(~occ)), name
        ours = median_ms(lambda: distance_transform(occ), args.repeats)
        scipy_ms = median_ms(lambda: ndimage.distance_transform_edt(~occ), args.repeats)
        speedup = speedup or scipy_ms / ours
        print(f"{name}: arena {ours:.3f} ms, scipy {scipy_ms:.3f} ms, {scipy_ms / ours:.2f}x (identical fields)")
    print(f"RESULT distance_field_speedup={speedup:.2f}")


if __name__ == "__main__":
    main()
