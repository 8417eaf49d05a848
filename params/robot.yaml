# Robot limits shared by the simulator and every planner (REP-103 units).
robot:
  ros__parameters:
    radius: 0.113        # m: the paper's TurtleBot3 Burger (Arena-Rosnav robot table)
    v_min: 0.0           # m/s
    v_max: 0.3           # m/s
    w_max: 2.7           # rad/s
    acc_v: 2.5           # m/s^2
    acc_w: 3.2           # rad/s^2
    control_dt: 0.1      # s
    lidar_beams: 360
    lidar_range_max: 3.5 # m
    lidar_range_min: 0.0 # m
