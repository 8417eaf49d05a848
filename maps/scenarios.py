"""Write the six evaluation scenarios in the paper's style: ``python maps/scenarios.py``.

Arena-Rosnav's published evaluation scenarios (simulator_setup/scenarios/eval/*.json) fix the
robot's start and goal 25-30 m apart, and give each dynamic obstacle its own short segment
(a start and one waypoint 1.3-6 m away, ``yoyo``) and a watcher: the obstacle stays still until
the robot comes within the watcher's range (1.3-5 m) of a point on or near its route. So the
obstacles cross or meet the robot's way for a while; none walls it off for the whole episode.

Here each obstacle is one group of count 1: ``waypoints`` [start, end], ``trigger`` the watcher.
The grid cell sets the speed (and picks the file by obstacle count); each episode's variety
comes from its seed: ``phase: random`` (where on its segment an obstacle waits) and ``jitter``
(the segment shifted by up to that many metres). The patterns follow the paper's figure
captions (office: 5 approaching from the side, 10 crossing and blocking the corridor, 20
crossing horizontally; empty: 5 crossing the path at random, 10 and 20 crossing
horizontally). This file is the one place the patterns are written; edit it and rerun.
"""
from __future__ import annotations

import math
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
RADIUS = [0.27, 0.3]  # the paper's obstacles
SPEED = 0.3  # the grid cell overrides it
JITTER = 0.4
# The robot's routes (start -> goal, A* through the doors), used to place watchers.
OFFICE_START, OFFICE_GOAL = [2.5, 7.0, math.pi / 2], [17.0, 22.0]
EMPTY_START, EMPTY_GOAL = [3.0, 3.0, math.pi / 4], [22.0, 22.0]


def obstacle(a, b, watcher, watch_range, note=""):
    """One obstacle going back and forth between a and b, waiting for the robot at ``watcher``."""
    seg = math.dist(a, b)
    assert 1.3 - 1e-9 <= seg <= 6.0 + 1e-9, (note, seg)  # the paper's segment lengths
    assert 1.3 <= watch_range <= 5.0, (note, watch_range)  # and watcher ranges
    return {"count": 1, "radius": RADIUS, "speed": SPEED, "motion": "waypoints",
            "waypoints": [[round(a[0], 2), round(a[1], 2)], [round(b[0], 2), round(b[1], 2)]], "mode": "yoyo",
            "trigger": {"position": [round(watcher[0], 2), round(watcher[1], 2)], "range": watch_range},
            "jitter": JITTER, "phase": "random"}


def crossing(centre, angle_deg, length, watch_range, offset=0.0):
    """A segment of ``length`` through ``centre`` at ``angle_deg``, its watcher at the centre;
    ``offset`` moves the segment's middle off the centre along it (m)."""
    ux, uy = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    mx, my = centre[0] + offset * ux, centre[1] + offset * uy
    a = (mx - 0.5 * length * ux, my - 0.5 * length * uy)
    b = (mx + 0.5 * length * ux, my + 0.5 * length * uy)
    return obstacle(a, b, centre, watch_range)


def along(route, s):
    """The point at distance s [m] along a polyline."""
    for p, q in zip(route[:-1], route[1:]):
        seg = math.dist(p, q)
        if s <= seg:
            f = s / seg
            return (p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1]))
        s -= seg
    return tuple(route[-1])


# --- office: start room (bottom left) -> door (2.7, 11) -> corridor east -> door (16.7, 14) -> goal room
def office_5():
    return [  # from the side: out of the crossing corridors, the doors and across the rooms
        obstacle((12.5, 17.5), (12.5, 12.5), (9.5, 12.5), 4.0),    # down the north corridor
        obstacle((12.5, 7.5), (12.5, 12.2), (10.0, 12.5), 4.0),    # up the south corridor
        obstacle((8.7, 8.0), (8.7, 12.8), (7.0, 12.5), 3.0),       # out of the east start-side room
        obstacle((0.8, 9.0), (4.8, 9.0), (2.6, 8.0), 2.0),         # across the start room
        obstacle((19.0, 17.0), (14.6, 17.0), (16.7, 15.5), 3.0),   # across the goal room
    ]


def office_10():
    # Crossing and blocking the corridor: each goes from a wall to the corridor's middle in front
    # of the robot once the robot is near, and back, alternately from the south and the north
    # wall, so that half the corridor is blocked for a while and the other half stays open.
    # Six in the west corridor, two across the crossing of the corridors, two in the goal room.
    out = [obstacle((x, 11.5 if k % 2 == 0 else 13.5), (x, 12.8 if k % 2 == 0 else 12.2), (x - 1.5, 12.5), 2.0)
           for k, x in enumerate([4.5, 6.7, 8.9, 11.1, 13.3, 15.5])]
    out += [obstacle((12.5, 9.5), (12.5, 12.3), (10.5, 12.5), 2.5), obstacle((12.5, 15.5), (12.5, 12.7), (11.0, 12.5), 2.5)]
    out += [obstacle((14.6, y), (19.0, y), (16.8, y - 1.5), 2.5) for y in (16.5, 21.5)]
    return out


def office_20():
    # Crossing horizontally: head-on and overtaking traffic on the corridor's middle lane (the
    # robot passes on either side; the A* path runs along the walls' inflation, so a lane
    # beside a wall would leave no way past), and across the start and goal rooms.
    out = []
    for k, x in enumerate([3.5, 5.5, 7.5, 9.5, 11.5, 13.5, 15.5, 17.5]):
        a, b = (x, 12.5), (x + 3.0, 12.5)
        out.append(obstacle(b if k % 2 else a, a if k % 2 else b, (x - 1.0, 12.5), 3.0))
    for y in (7.5, 8.7, 9.9):  # start room, across the way to the door
        out.append(obstacle((0.8, y), (4.8, y), (2.6, y - 1.0), 2.5))
    out.append(obstacle((0.8, 12.5), (3.5, 12.5), (2.7, 11.0), 2.5))  # the corridor's west end
    for y in (15.5, 16.7, 17.9, 21.3, 22.5, 23.7):  # goal room, below and above its desk
        out.append(obstacle((14.6, y), (19.0, y), (16.8, y - 1.5), 3.0))
    for x in (19.5, 22.0):  # the corridor east of the goal door
        out.append(obstacle((x, 12.5), (x - 3.0, 12.5), (16.7, 12.5), 2.5))
    return out


# --- empty: a diagonal of 26.9 m from (3, 3) to (22, 22)
ROUTE = [EMPTY_START[:2], EMPTY_GOAL]


def empty_5():
    # Crossing the path at random angles and places (the angles and places are fixed; the
    # phase and jitter vary per episode).
    return [crossing(along(ROUTE, s), ang, 5.0, 4.0, off)
            for s, ang, off in [(5.0, 100.0, 0.5), (9.5, 20.0, -0.8), (14.0, 150.0, 0.3),
                                (18.5, 70.0, -0.5), (22.0, 170.0, 0.8)]]


def empty_horizontal(n):
    # Crossing horizontally, evenly along the route, alternately from the left and the right.
    return [crossing(along(ROUTE, 3.0 + (20.5 * k) / (n - 1)), 0.0 if k % 2 else 180.0, 5.0, 3.5)
            for k in range(n)]


def write(map_name, n, obstacles, start, goal, pattern):
    data = {"name": f"{map_name}_obstacles_{n}",
            "description": f"{pattern}; paper-style segments and watchers, written by maps/scenarios.py",
            "start": [round(v, 4) for v in start], "goal": goal, "obstacles": obstacles}
    assert len(obstacles) == n
    path = HERE / map_name / "scenarios" / f"obstacles_{n}.yaml"
    head = f"# Paper pattern ({map_name}, {n}): {pattern}.\n# Generated by maps/scenarios.py: edit that file, not this one.\n"
    path.write_text(head + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    return path


def main():
    write("office", 5, office_5(), OFFICE_START, OFFICE_GOAL, "5 obstacles approach the robot from the side")
    write("office", 10, office_10(), OFFICE_START, OFFICE_GOAL, "10 obstacles cross and block the corridor")
    write("office", 20, office_20(), OFFICE_START, OFFICE_GOAL, "20 obstacles cross horizontally")
    write("empty", 5, empty_5(), EMPTY_START, EMPTY_GOAL, "5 obstacles cross the robot's path at random")
    write("empty", 10, empty_horizontal(10), EMPTY_START, EMPTY_GOAL, "10 obstacles cross horizontally")
    write("empty", 20, empty_horizontal(20), EMPTY_START, EMPTY_GOAL, "20 obstacles cross horizontally")


if __name__ == "__main__":
    main()
