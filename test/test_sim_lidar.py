"""Lidar rays against hand-computed distances on small hand-made worlds."""
import math

import numpy as np
import pytest

from arena_sim.lidar import ANGLE_MIN, angle_increment, scan
from arena_sim.world import World

RES = 0.05


def box_world(n=40, origin=(-1.0, -1.0), shape=None):
    """A box with one-cell walls; free interior from origin + 0.05 to origin + n*0.05 - 0.05."""
    h, w = shape or (n, n)
    occ = np.zeros((h, w), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return World(occupied=occ, resolution=RES, origin=origin)


def beam(angle_deg):
    """Index of the beam pointing at ``angle_deg`` in the robot frame (360 beams)."""
    return int(round((math.radians(angle_deg) - ANGLE_MIN) / angle_increment(360))) % 360


def test_axis_and_diagonal_beams_hit_the_box_walls_exactly():
    world = box_world()  # inner faces at x, y = +-0.95
    r = scan(world, (0.0, 0.0, 0.0), 360, 3.5)
    assert r.dtype == np.float32 and r.shape == (360,)
    assert r[beam(0)] == pytest.approx(0.95, abs=1e-6)
    assert r[beam(180)] == pytest.approx(0.95, abs=1e-6)  # beam 0, angle -pi
    assert r[0] == pytest.approx(0.95, abs=1e-6)
    assert r[beam(90)] == pytest.approx(0.95, abs=1e-6)
    assert r[beam(-90)] == pytest.approx(0.95, abs=1e-6)
    assert r[beam(45)] == pytest.approx(0.95 * math.sqrt(2), abs=1e-6)
    assert r[beam(20)] == pytest.approx(0.95 / math.cos(math.radians(20)), abs=1e-6)
    assert r[beam(-70)] == pytest.approx(0.95 / math.cos(math.radians(20)), abs=1e-6)


def test_off_centre_rotated_pose_non_square_offset_map():
    # 60 x 30 cells (3 m wide, 1.5 m high) with origin (2, -3): inner faces x in [2.05, 4.95], y in [-2.95, -1.55].
    world = box_world(origin=(2.0, -3.0), shape=(30, 60))
    x, y, th = 3.0, -2.5, math.radians(30)
    r = scan(world, (x, y, th), 360, 3.5)
    # Beam at robot angle 0 points at world angle 30 deg: hits the top face y = -1.55 first.
    t_top = (-1.55 - y) / math.sin(th)
    t_right = (4.95 - x) / math.cos(th)
    assert r[beam(0)] == pytest.approx(min(t_top, t_right), abs=1e-6)
    # Robot angle -30 deg points along world +x: right face.
    assert r[beam(-30)] == pytest.approx(4.95 - x, abs=1e-6)
    # Robot angle 150 deg points along world -x: left face.
    assert r[beam(150)] == pytest.approx(x - 2.05, abs=1e-6)
    # Robot angle 60 deg points along world +y.
    assert r[beam(60)] == pytest.approx(-1.55 - y, abs=1e-6)


def test_obstacle_circle_hits_and_shadows_wall():
    world = box_world()
    obstacles = np.array([[0.5, 0.0, 0.0, 0.0, 0.2]])
    r = scan(world, (0.0, 0.0, 0.0), 360, 3.5, obstacles)
    assert r[beam(0)] == pytest.approx(0.3, abs=1e-6)
    a = math.radians(10)
    d_perp = 0.5 * math.sin(a)
    expected = 0.5 * math.cos(a) - math.sqrt(0.2 ** 2 - d_perp ** 2)
    assert r[beam(10)] == pytest.approx(expected, abs=1e-6)
    # 30 deg misses the circle (0.5 sin 30 = 0.25 > 0.2) and sees the wall.
    assert r[beam(30)] == pytest.approx(0.95 / math.cos(a * 3), abs=1e-6)
    # Behind the robot the obstacle plays no part.
    assert r[beam(180)] == pytest.approx(0.95, abs=1e-6)


def test_no_return_is_inf_and_range_max_applies():
    world = box_world(n=200, origin=(0.0, 0.0))  # 10 m box, robot in the middle
    r = scan(world, (5.0, 5.0, 0.3), 360, 3.5)
    assert np.all(np.isposinf(r))
    r = scan(world, (0.5, 5.0, 0.0), 360, 3.5)
    assert r[beam(180)] == pytest.approx(0.45, abs=1e-6)
    assert np.isposinf(r[beam(0)])
    # A wall just inside range_max returns; just beyond does not.
    assert scan(world, (4.0, 5.0, 0.0), 360, 5.951)[beam(0)] == pytest.approx(5.95, abs=1e-6)
    assert np.isposinf(scan(world, (4.0, 5.0, 0.0), 360, 5.949)[beam(0)])


def test_inner_wall_and_robot_inside_obstacle():
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 30] = True  # a wall whose left face is at x = 1.5
    world = World(occupied=occ, resolution=RES, origin=(0.0, 0.0))
    r = scan(world, (0.2, 1.0, 0.0), 360, 3.5)
    assert r[beam(0)] == pytest.approx(1.3, abs=1e-6)
    assert r[beam(180)] == pytest.approx(0.2, abs=1e-6)  # outside the grid counts as occupied
    r = scan(world, (0.5, 1.0, 0.0), 360, 3.5, np.array([[0.5, 1.0, 0, 0, 0.3]]))
    assert np.all(r == 0.0)


def test_scan_points_lie_on_walls():
    from arena_sim.types import Observation

    world = box_world()
    r = scan(world, (0.1, -0.2, 1.0), 360, 3.5)
    obs = Observation(stamp=0, pose=np.array([0.1, -0.2, 1.0]), velocity=np.zeros(2), scan=r,
                      angle_min=ANGLE_MIN, angle_increment=angle_increment(360), range_max=3.5, goal=np.zeros(2))
    pts = obs.scan_points()
    assert len(pts) == 360
    assert np.allclose(np.max(np.abs(pts), axis=1), 0.95, atol=1e-5)
