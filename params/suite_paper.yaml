# The paper's evaluation grid (Table I, "Quantitative evaluations"): both maps x 5/10/20
# dynamic obstacles x 0.1/0.2/0.3 m/s x every planner, 100 episodes per map and cell, on the
# final suite seed 4242 (never used for calibration, 100, or checkpoint choice, 200).
#   python -m arena_eval.suite --suite params/suite_paper.yaml --out results/paper --jobs 2
# The committed final table was run in chunks, one suite per planner group (same grid, same seed,
# so the same episodes): params/suite_final_conventional.yaml and params/suite_final_drl.yaml.
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [dwa, mpc, teb, drl]
    episodes: 100
    seed: 4242
    waypoint_mode: ""          # "" = params/waypoint.yaml (spatial_horizon)
