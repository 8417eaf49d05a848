# Timed Elastic Band (arena_planners/teb.py), hosted by the generic local-planner node.
# Robot limits (velocities, accelerations, radius, control step) come from params/robot.yaml.
local_planner:
  ros__parameters:
    planner: teb
    dt_ref: 0.3                     # target time between band poses [s]
    dt_hysteresis: 0.1              # resize the band when dT leaves dt_ref +- this [s]
    min_samples: 3                  # fewest poses in the band
    max_samples: 40                 # most poses in the band
    outer_iterations: 3             # resize + associate + optimise rounds per call
    inner_iterations: 6             # Levenberg-Marquardt iterations per round
    min_obstacle_dist: 0.1          # wanted gap between the robot disc and a scan hit [m]
    obstacle_range: 2.0             # scan hits farther from the robot are ignored [m]
    obstacles_per_pose: 3           # nearest scan hits associated with each pose
    penalty_epsilon: 0.02           # safety margin inside the velocity limits [m/s, rad/s]
    weight_time: 1.0                # time optimality
    weight_velocity: 2.0            # velocity limits
    weight_acceleration: 10.0       # acceleration limits
    weight_kinematics_nh: 1000.0    # non-holonomic kinematics (poses on arcs)
    weight_kinematics_forward: 1000.0  # forward driving (the robot cannot reverse)
    weight_obstacle: 50.0           # clearance from scan hits
    feasibility_poses: 5            # poses from the start whose path is checked against the scan
    reinit_distance: 1.0            # re-initialise the band when the subgoal jumps farther [m]
