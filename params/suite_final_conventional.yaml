# Table I's conventional rows (issue 13): params/suite_paper.yaml's grid and seed for dwa, mpc and teb.
# Run in chunks of episodes, each committed under docs/results/final_conventional/:
#   python -m arena_eval.suite --suite params/suite_final_conventional.yaml --out docs/results/final_conventional --jobs 2 --episodes 10 [--resume]
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [dwa, mpc, teb]
    episodes: 100
    seed: 4242
    waypoint_mode: ""          # "" = params/waypoint.yaml (spatial_horizon)
