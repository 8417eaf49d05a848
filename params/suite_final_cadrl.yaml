# Table I's CADRL row (issue 15): the final grid and seed of the other planners, for the shipped cadrl model.
#   python -m arena_eval.suite --suite params/suite_final_cadrl.yaml --out docs/results/final_cadrl --jobs 2 --episodes 10 [--resume]
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [cadrl]
    episodes: 100
    seed: 4242
    waypoint_mode: ""          # "" = params/waypoint.yaml (spatial_horizon)
