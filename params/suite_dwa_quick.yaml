# The paper's grid for DWA alone, 20 episodes per cell (same seeds as suite_paper.yaml).
#   python -m arena_eval.suite --suite params/suite_dwa_quick.yaml --out results/dwa_quick --jobs 2
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [dwa]
    episodes: 20
    seed: 1
    waypoint_mode: spatial_horizon
