# A* global planner (arena_planners/astar.py). Inflation radius = robot radius
# (params/robot.yaml) + inflation_margin.
global_planner:
  ros__parameters:
    inflation_margin: 0.15   # m beyond the robot radius: paths keep clear of walls, doors stay open
    smoothing: true          # shortcut the grid path by straight, inflation-free segments
    obstacle_layer: true     # mark the current scan's hits into the grid before planning
    snap_distance: 1.0       # m: farthest a start/goal inside the inflation is moved to free space
    snap_goal: true          # false: a goal inside the inflation is a PlanningError
    jump_points: true        # jump-point search: same optimal cost as plain A*, fewer heap operations
