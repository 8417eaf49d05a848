# The paper's second claim on Table I's episodes (issue 13): DWA with the subsample waypoint baseline,
# the same grid and seed 4242 as params/suite_final_conventional.yaml (whose dwa rows use the spatial horizon).
#   python -m arena_eval.suite --suite params/suite_final_dwa_subsample.yaml --out docs/results/final_dwa_subsample --jobs 2 --episodes 10 [--resume]
#   python -m arena_eval.tables docs/results/final_conventional --compare docs/results/final_dwa_subsample
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [dwa]
    episodes: 100
    seed: 4242
    waypoint_mode: subsample
