"""DWA's compiled kernels against the vectorised numpy formulation they replaced, same process.

    .venv/bin/python bench/dwa_kernels.py [--episodes 2] [--repeats 5]

Records the observations DWA meets on office with 10 obstacles at 0.2 m/s (as
bench/local_planners.py does), then times ``DWAPlanner.compute`` on all of them with the shipped
compiled ``arc_geometry`` and ``project_on_polyline`` and with the numpy versions below (the code
as it was before, kept here as the baseline), alternating the two over ``--repeats`` rounds so
the machine's load hits both alike. Also counts the observations on which the two give the same
command (exactly). Last lines: ``RESULT dwa_median_ms=<n> ms`` (compiled) and
``RESULT dwa_kernel_speedup=<x> x`` (median over rounds of numpy median / compiled median).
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

from arena_planners import dwa  # noqa: E402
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


def timed_pass(planner, observations) -> tuple[float, list]:
    """Median wall ms per compute() call, and the commands."""
    planner.reset()
    times, commands = [], []
    for obs in observations:
        t0 = time.perf_counter()
        commands.append(planner.compute(obs))
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times)), commands


def use(kernels) -> None:
    dwa.arc_geometry, dwa.project_on_polyline = kernels


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--episode-s", type=float, default=40.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    robot = RobotParams.load()
    observations = record(robot, args.episodes, args.episode_s, 10, 1)
    compiled = (dwa.arc_geometry, dwa.project_on_polyline)
    baseline = (numpy_arc_geometry, numpy_project_on_polyline)
    planner = make_planner("dwa", robot)
    use(compiled)
    timed_pass(planner, observations)  # compiles (or loads the cache)
    med = {"compiled": [], "numpy": []}
    same = None
    for r in range(args.repeats):
        order = ("compiled", "numpy") if r % 2 == 0 else ("numpy", "compiled")
        out = {}
        for name in order:
            use(compiled if name == "compiled" else baseline)
            t, out[name] = timed_pass(planner, observations)
            med[name].append(t)
        same = sum(a == b for a, b in zip(out["compiled"], out["numpy"]))
    use(compiled)
    ratios = [n / c for n, c in zip(med["numpy"], med["compiled"])]
    print(f"{len(observations)} observations (office, 10 obstacles); load average {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} CPUs")
    print(f"same command on {same} of {len(observations)} observations")
    for name, ts in med.items():
        print(f"{name:8s} median ms per call: {', '.join(f'{t:.3f}' for t in ts)}")
    print(f"RESULT dwa_median_ms={statistics.median(med['compiled']):.3f} ms")
    print(f"RESULT dwa_kernel_speedup={statistics.median(ratios):.2f} x")


if __name__ == "__main__":
    main()
