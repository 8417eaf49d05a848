# DWA's quick grid (params/suite_dwa_quick.yaml) for the shipped DRL model: same maps, obstacle
# counts, speeds, episodes and seed, so every episode meets the scenario DWA, MPC and TEB met.
#   python -m arena_eval.suite --suite params/suite_drl_quick.yaml --out results/drl_quick --jobs 2
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [drl]
    episodes: 20
    seed: 1
    waypoint_mode: spatial_horizon
