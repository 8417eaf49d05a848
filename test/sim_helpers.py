"""Small hand-made worlds and scenarios for the simulator tests."""
import numpy as np

from arena_sim.scenario import parse
from arena_sim.types import RobotParams
from arena_sim.world import World

RES = 0.05


def box_world(w_m=4.0, h_m=2.0, origin=(0.0, 0.0), name="box"):
    """A box with one-cell walls: free interior from origin + 0.05 to origin + size - 0.05."""
    h, w = int(round(h_m / RES)), int(round(w_m / RES))
    occ = np.zeros((h, w), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return World(occupied=occ, resolution=RES, origin=origin, name=name)


def scenario(world, robot=None, **data):
    """A validated Scenario from keyword YAML data."""
    return parse(dict(data), "<test>").validated(world, robot or RobotParams.load())
