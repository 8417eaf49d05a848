"""Training of the learned local planners (shared by every learned planner: ARENA's ``drl`` now,
CADRL next).

env.py (the gymnasium environment ``Arena-v0`` and its batched form; importing it registers
``Arena-v0``), episodes.py (drawing one training episode), worlds.py (random training
worlds), curriculum.py (stages moved by the rolling success rate). The environment sits above
the simulator, the global planner and the waypoint rule, which it calls as deployment does.
"""
