"""DWA as shipped (compiled loops) against the numpy formulations it replaced, same process.

    .venv/bin/python bench/dwa_kernels.py [--episodes 2] [--repeats 5]

Records the observations DWA meets on office with 10 obstacles at 0.2 m/s (as
bench/local_planners.py does), then times the command on all of them three ways, in turn
over ``--repeats`` rounds so the machine's load hits all alike:

- ``compiled``: ``DWAPlanner.compute`` as shipped (arena_planners/dwa_compiled.py);
- ``numpy+kernels``: ``arena_planners.dwa_numpy.compute``, the numpy formulation with the compiled
  ``arc_geometry`` and ``project_on_polyline`` (the code of commit c58c768);
- ``numpy``: the same with the numpy versions of those two below (the code before commit ee7d179).

Also counts the observations on which each gives the shipped command (exactly). Last lines:
``RESULT dwa_median_ms=<n> ms`` (compiled), ``RESULT dwa_speedup_vs_numpy_kernels=<x> x`` and
``RESULT dwa_speedup_vs_numpy=<x> x`` (median over rounds of the ratio of medians).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from local_planners import record  # noqa: E402

from arena_planners import dwa, dwa_numpy  # noqa: E402
from arena_planners.base import make_planner  # noqa: E402
from arena_sim.types import RobotParams  # noqa: E402


def numpy_arc_geometry(v: np.ndarray, w: np.ndarray, t: float, pts: np.ndarray, contact_radius: float):
    """arena_planners.dwa.arc_geometry as it was before it was compiled (commit ee7d179): vectorised numpy."""
    m = contact_radius
    if len(pts) == 0:
        return np.full(v.shape, np.inf), np.full(v.shape, np.inf), np.full(v.shape, np.inf)
    x1, y1, _ = dwa.arc_ends(v, w, t)
    px, py = pts[None, :, 0], pts[None, :, 1]
    d_start = np.sqrt(px * px + py * py).min()
    ex, ey = px - x1[:, None], py - y1[:, None]
    d_end = np.sqrt(ex * ex + ey * ey).min(axis=1)
    clear = np.minimum(d_end, d_start)
    contact = np.full(v.shape, np.inf)
    curved = np.abs(w) >= 1e-9
    s = ~curved
    if s.any():  # straight: the segment 0 -> L along +x (mirrored when driving backwards)
        sgn = np.where(v[s, None] < 0, -1.0, 1.0)
        qx, length = px * sgn, np.abs(v[s, None]) * t
        dx = qx - np.clip(qx, 0.0, length)
        clear[s] = np.sqrt(dx * dx + py * py).min(axis=1)
        with np.errstate(invalid="ignore"):
            s_in = qx - np.sqrt(m * m - py * py)  # nan where the line misses the disc
        hit = (s_in >= 0) & (s_in <= length)
        contact[s] = np.where(hit, s_in, np.inf).min(axis=1)
    if curved.any():
        wc = w[curved, None]
        r = v[curved, None] / wc  # signed turning radius; centre (0, r); angle about it grows at rate w
        rho = np.abs(r)
        a0 = np.where(r >= 0, -0.5 * np.pi, 0.5 * np.pi)
        dy = py - r
        delta = (np.arctan2(dy, px) - a0) * np.sign(wc)  # swept angle at the point, in (-3pi/2, 3pi/2)
        delta += (delta < 0) * (2 * np.pi)
        sweep = np.abs(wc) * t
        rc = np.sqrt(px * px + dy * dy)
        ring = np.abs(rc - rho)  # distance to the full circle of the path
        meets = (ring < m) & (rho > 1e-9)
        clear[curved] = np.minimum(clear[curved], np.where(delta <= sweep, ring, np.inf).min(axis=1))
        with np.errstate(divide="ignore", invalid="ignore"):
            gamma = np.arccos(np.clip((rho * rho + rc * rc - m * m) / (2 * rho * rc), -1.0, 1.0))
        phi = delta - gamma
        phi += (phi < 0) * (2 * np.pi)
        hit = meets & (phi <= sweep)
        contact[curved] = np.where(hit, rho * phi, np.inf).min(axis=1)
    return clear, d_end, contact


def numpy_project_on_polyline(p: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """arena_planners.geometry.project_on_polyline before it was compiled (commit ee7d179)."""
    if len(line) == 1:
        return np.linalg.norm(p - line[0], axis=1), np.zeros(len(p))
    a, e = line[:-1], np.diff(line, axis=0)
    ee = np.maximum((e * e).sum(1), 1e-12)
    s = np.clip(((p[:, None, :] - a[None]) * e[None]).sum(2) / ee[None], 0.0, 1.0)
    foot = a[None] + s[..., None] * e[None]
    d2 = ((p[:, None, :] - foot) ** 2).sum(2)
    seg = np.argmin(d2, axis=1)
    rows = np.arange(len(p))
    start = np.concatenate([[0.0], np.cumsum(np.sqrt(ee))])[:-1]
    return np.sqrt(d2[rows, seg]), start[seg] + s[rows, seg] * np.sqrt(ee[seg])


def timed_pass(compute, observations) -> tuple[float, list]:
    """Median wall ms per ``compute(obs)`` call, and the commands."""
    times, commands = [], []
    for obs in observations:
        t0 = time.perf_counter()
        commands.append(compute(obs))
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times)), commands


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--episode-s", type=float, default=40.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    robot = RobotParams.load()
    observations = record(robot, args.episodes, args.episode_s, 10, 1)
    planner = make_planner("dwa", robot)
    kernels = (dwa.arc_geometry, dwa_numpy.project_on_polyline)
    numpy_kernels = (numpy_arc_geometry, numpy_project_on_polyline)

    def run(name):
        dwa.arc_geometry, dwa_numpy.project_on_polyline = numpy_kernels if name == "numpy" else kernels
        planner.reset()
        try:
            return timed_pass(planner.compute if name == "compiled" else lambda o: dwa_numpy.compute(planner, o),
                              observations)
        finally:
            dwa.arc_geometry, dwa_numpy.project_on_polyline = kernels

    names = ("compiled", "numpy+kernels", "numpy")
    for name in names:
        run(name)  # compiles (or loads the cache)
    med = {name: [] for name in names}
    same = {}
    for r in range(args.repeats):
        out = {}
        for name in names[r % 3:] + names[:r % 3]:  # each goes first in turn
            t, out[name] = run(name)
            med[name].append(t)
        same = {name: sum(a == b for a, b in zip(out[name], out["compiled"])) for name in names[1:]}
    print(f"{len(observations)} observations (office, 10 obstacles); load average {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} CPUs")
    for name, count in same.items():
        print(f"{name}: the shipped command on {count} of {len(observations)} observations")
    for name, ts in med.items():
        print(f"{name:14s} median ms per call: {', '.join(f'{t:.3f}' for t in ts)}")
    for name in names[1:]:
        ratios = [b / c for b, c in zip(med[name], med["compiled"])]
        key = name.replace("+", "_")
        print(f"RESULT dwa_speedup_vs_{key}={statistics.median(ratios):.2f} x")
    print(f"RESULT dwa_median_ms={statistics.median(med['compiled']):.3f} ms")


if __name__ == "__main__":
    main()
