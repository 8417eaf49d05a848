# Table I's ARENA row (issue 13): params/suite_paper.yaml's grid and seed for the shipped drl model.
#   python -m arena_eval.suite --suite params/suite_final_drl.yaml --out docs/results/final_drl --jobs 2 --episodes 10 [--resume]
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [drl]
    episodes: 100
    seed: 4242
    waypoint_mode: ""          # "" = params/waypoint.yaml (spatial_horizon)
