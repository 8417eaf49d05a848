# CasADi MPC (arena_planners/mpc.py), hosted by the generic local-planner node.
# Robot limits (velocities, accelerations, radius, control step) come from params/robot.yaml.
local_planner:
  ros__parameters:
    planner: mpc
    horizon: 20            # prediction horizon N [steps]
    dt: 0.1                # prediction step [s]
    solver: fatrop         # fatrop (exploits the stage structure) | ipopt
    max_iter: 100          # solver iteration limit
    tol: 0.001             # solver convergence tolerance
    mu_init: 0.01          # initial barrier parameter (small: the warm start is near the solution)
    cold_mu_init: 0.1      # initial barrier of a solve from standing still (after a reset or a failed solve)
    max_obstacles: 10      # most obstacle circles kept from the scan (nearest first)
    obstacle_cell: 0.2     # scan hits are clustered into cells of this size [m]
    obstacle_range: 2.0    # scan hits farther from the robot are ignored [m]
    safety_margin: 0.1     # wanted gap between the robot disc and an obstacle circle [m] (soft)
    weight_track: 5.0      # tracking of the local plan (points at v_max spacing)
    weight_heading: 1.0    # alignment with the local plan's direction
    weight_goal: 0.5       # running distance to the subgoal
    weight_terminal: 10.0  # terminal distance to the subgoal
    weight_w: 0.05         # angular velocity effort
    weight_dv: 1.0         # smoothness of v (change per step)
    weight_dw: 0.1         # smoothness of w (change per step)
    weight_slack: 100.0    # linear penalty on obstacle slack (exact penalty)
    weight_slack2: 1000.0  # quadratic penalty on obstacle slack
