# The paper's evaluation grid (Table "Quantitative evaluations"): both maps x 5/10/20
# dynamic obstacles x 0.1/0.2/0.3 m/s x every planner, 100 episodes per cell.
#   python -m arena_eval.suite --suite params/suite_paper.yaml --out results/paper --jobs 2
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [dwa, mpc, teb, drl]
    episodes: 100
    seed: 1
    waypoint_mode: ""          # "" = params/waypoint.yaml (spatial_horizon)
