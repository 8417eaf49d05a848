# The DWA row of the final grid (seed 4242), rerun on the compiled DWA kernels (issue 14): first 10 episodes per map and cell.
#   python -m arena_eval.suite --suite docs/results/dwa_compiled_check/suite.yaml --out DIR --jobs 1 --episodes 10
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [dwa]
    episodes: 100
    seed: 4242
    waypoint_mode: ""          # "" = params/waypoint.yaml (spatial_horizon)
