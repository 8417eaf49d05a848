# Intermediate planner (arena_waypoint/waypoint.py): the paper's spatial horizon
# (Algorithm 1) or the subsample baseline.
waypoint_generator:
  ros__parameters:
    mode: spatial_horizon     # spatial_horizon | subsample
    d_ahead: 1.55             # m, radius of the horizon R(robot, d_ahead)
    t_lim: 4.0                # s, stuck when moved less than stuck_distance for this long
    off_course_distance: 1.0  # m, replan when farther than this from the global path
    stuck_distance: 0.2       # m
    max_arc_ratio: 2.0        # intersections count up to this * d_ahead along the path ahead
    subsample_spacing: 1.0    # m, subsample mode: spacing of the path samples
    reach_distance: 0.5       # m, subsample mode: next sample once this close
