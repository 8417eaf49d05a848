"""CADRL (GA3C-CADRL, Everett, Chen and How 2018): the learned planner that sees the other agents,
not the lidar. ``observation`` builds its input, ``network`` reads it, ``planner`` deploys it."""
