# Dynamic Window Approach (arena_planners/dwa.py), hosted by the generic local-planner node.
# Robot limits (velocities, accelerations, radius, control step) come from params/robot.yaml.
local_planner:
  ros__parameters:
    planner: dwa
    v_samples: 9                 # linear velocity samples across the dynamic window
    w_samples: 15                # angular velocity samples across the dynamic window
    sim_time: 2.0                # forward-simulation horizon of each arc [s]
    safety_margin: 0.1           # arcs that cannot stop before coming this close (disc to scan hit) are inadmissible [m]
    clearance_max: 0.5           # clearance beyond the margin at which the clearance cost is zero [m]
    forward_point_distance: 0.3  # the path cost also counts a point this far ahead of the stop pose [m]
    weight_heading: 0.4          # heading of the arc's end towards the subgoal
    weight_goal: 1.0             # distance still to go along the local plan
    weight_path: 0.6             # distance from the local plan
    weight_clearance: 3.0        # clearance from the scan hits along the arc and at its end (fades near the subgoal)
    weight_speed: 0.2            # prefer fast arcs
