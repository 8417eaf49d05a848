"""Which agents the robot can see: the lidar as an occlusion test for ground-truth positions.

The simulator hands CADRL every obstacle's true position, also those behind a wall. A deployed
CADRL gets its agents from a detector over its own sensors (Everett et al. track pedestrians
with lidar and camera), which sees none of those. An agent counts as seen when some beam that
points at its disc travels at least to the disc's near edge (or to the lidar's range) before it
returns.
"""
from __future__ import annotations

import numpy as np


def visible_agents(pose: np.ndarray, agents: np.ndarray, scan: np.ndarray, angle_min: float,
                   angle_increment: float, range_max: float, slack: float = 0.05) -> np.ndarray:
    """Boolean (k,) for ``agents`` (k, 5: x, y, vx, vy, radius, map frame): True where a beam of
    ``scan`` (REP-117: +inf for no return) reaches the agent's disc within ``slack`` metres."""
    agents = np.asarray(agents, dtype=np.float64).reshape(-1, 5)
    if len(agents) == 0 or len(scan) == 0:
        return np.ones(len(agents), dtype=bool)
    n = len(scan)
    dx, dy = agents[:, 0] - pose[0], agents[:, 1] - pose[1]
    centre = np.hypot(dx, dy)
    radius = agents[:, 4]
    near_edge = np.maximum(centre - radius, 0.0)
    bearing = np.arctan2(dy, dx) - pose[2]
    half = np.arcsin(np.clip(radius / np.maximum(centre, 1e-9), 0.0, 1.0))  # half the disc's angular width
    # Beams within each disc's angular width (at least the one nearest its bearing).
    width = np.ceil(half / angle_increment).astype(int)
    centre_beam = np.round((np.mod(bearing - angle_min, 2 * np.pi)) / angle_increment).astype(int)
    span = int(width.max(initial=0))
    offsets = np.arange(-span, span + 1)
    beams = np.mod(centre_beam[:, None] + offsets[None], n)  # (k, 2 span + 1)
    in_disc = np.abs(offsets)[None] <= width[:, None]
    ranges = np.asarray(scan, dtype=np.float64)[beams]
    reach = np.where(np.isfinite(ranges), ranges, np.inf)
    needed = np.minimum(near_edge, float(range_max))[:, None] - slack
    return np.any(in_disc & (reach >= needed), axis=1)
