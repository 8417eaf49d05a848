"""CADRL's target on the local plan: the farthest plan point it can steer at straight without
cutting the plan's corners.

CADRL is blind to walls (the paper's baseline); walls reach it only through the global path.
The spatial horizon's subgoal is the path's intersection with a 1.55 m circle nearest the goal,
so where the path turns through a door, the straight line to it crosses the door frame, and a
robot that heads there pushes into the wall. The A* path keeps the inflation clearance from
every wall, so a straight line that stays within ``tolerance`` of the path (less than that
clearance minus the robot radius) keeps clear of walls too.
"""
from __future__ import annotations

import numpy as np


def plan_carrot(p: np.ndarray, plan: np.ndarray, tolerance: float) -> np.ndarray:
    """The farthest vertex k of ``plan`` (N, 2; from the robot's closest point on the path to the
    subgoal) such that, for it and every vertex before it, the plan's vertices between lie within
    ``tolerance`` of the straight line from the robot ``p`` to it. The plan's first vertex (the
    robot's foot on the path) is not tested: the robot may be off the path. The subgoal itself
    (the plan's end) when the whole plan passes.

    A polyline's distance to a segment is convex along each of its edges, so testing vertices
    tests the whole plan up to k.
    """
    plan = np.asarray(plan, dtype=np.float64).reshape(-1, 2)
    if len(plan) <= 2:
        return plan[-1].copy()
    ends = plan - p  # (N, 2) chords from the robot to each vertex
    inner = ends[1:-1]  # (N-2, 2) the vertices that can lie between
    dd = np.maximum((ends * ends).sum(1), 1e-18)
    t = np.clip(inner @ ends.T / dd, 0.0, 1.0)  # (N-2, N) foot of inner j on chord k
    dev = np.linalg.norm(inner[:, None, :] - t[..., None] * ends[None], axis=2)
    j, k = np.arange(1, len(plan) - 1)[:, None], np.arange(len(plan))[None]
    worst = np.where(j < k, dev, 0.0).max(axis=0)  # (N,) the worst inner vertex before k
    bad = np.flatnonzero(worst[2:] > tolerance)
    best = len(plan) - 1 if len(bad) == 0 else int(bad[0]) + 1
    return plan[best].copy()
