# The paper's baseline intermediate planner: DWA with fixed-spacing sub-sampling of the
# global path and no replanning, on the same grid and seeds as suite_dwa_quick.yaml.
#   python -m arena_eval.suite --suite params/suite_dwa_subsample.yaml --out results/dwa_subsample --jobs 2
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [dwa]
    episodes: 20
    seed: 1
    waypoint_mode: subsample
