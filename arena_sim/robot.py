"""Differential-drive (unicycle) robot: command clipping and one control step.

State: pose (x, y, theta) in the ``map`` frame [m, m, rad], velocity (v, w) [m/s, rad/s].
A command is clipped into the dynamic window (``command_window``: the velocity limits of
params/robot.yaml intersected with what the acceleration limits allow within one control
step), and the pose is integrated exactly along the resulting arc (constant v, w over the
step). The planners clip their commands with the same ``clip_command``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from arena_sim.types import RobotParams


def limits_array(robot: RobotParams) -> np.ndarray:
    """Robot limits packed for the compiled kernels: [v_min, v_max, w_max, acc_v, acc_w, dt]."""
    return np.array([robot.v_min, robot.v_max, robot.w_max, robot.acc_v, robot.acc_w, robot.control_dt])


@njit(cache=True)
def command_window(v_now, w_now, lim):
    """(v_lo, v_hi, w_lo, w_hi): the commands reachable within one control step from the
    velocity (v_now, w_now) under the acceleration limits, inside the velocity limits (the
    dynamic window). A velocity beyond the limits still gives a window inside them.

    ``lim`` is ``limits_array(robot)``. The one home of this rule: the simulator's
    ``clip_command`` and every local planner (DWA samples this window; MPC and TEB clip their
    solution into it) call it.
    """
    v_min, v_max, w_max, acc_v, acc_w, dt = lim[0], lim[1], lim[2], lim[3], lim[4], lim[5]
    dv = acc_v * dt
    dw = acc_w * dt
    v_lo = min(max(v_now - dv, v_min), v_max)
    v_hi = min(max(v_now + dv, v_min), v_max)
    w_lo = min(max(w_now - dw, -w_max), w_max)
    w_hi = min(max(w_now + dw, -w_max), w_max)
    return v_lo, v_hi, w_lo, w_hi


@njit(cache=True)
def clip_command(v_cmd, w_cmd, v_now, w_now, lim):
    """The command (v, w) clipped into ``command_window(v_now, w_now, lim)``: the velocity limits
    and what the acceleration limits allow within one control step. A NaN command counts as a stop.

    ``lim`` is ``limits_array(robot)``. Callable from Python (the planners) and from the
    compiled simulator step alike.
    """
    if not (v_cmd == v_cmd):  # NaN
        v_cmd = 0.0
    if not (w_cmd == w_cmd):
        w_cmd = 0.0
    v_lo, v_hi, w_lo, w_hi = command_window(v_now, w_now, lim)
    return min(max(v_cmd, v_lo), v_hi), min(max(w_cmd, w_lo), w_hi)


@njit(cache=True)
def wrap_angle(a):
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def integrate(x, y, th, v, w, dt):
    """Exact unicycle motion over ``dt`` at constant (v, w); returns the new (x, y, theta)."""
    if abs(w) < 1e-9:
        nx = x + v * dt * math.cos(th)
        ny = y + v * dt * math.sin(th)
    else:
        r = v / w
        nx = x + r * (math.sin(th + w * dt) - math.sin(th))
        ny = y - r * (math.cos(th + w * dt) - math.cos(th))
    return nx, ny, wrap_angle(th + w * dt)
