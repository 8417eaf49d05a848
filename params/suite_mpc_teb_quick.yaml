# DWA's quick grid (params/suite_dwa_quick.yaml) for MPC and TEB: same maps, obstacle counts,
# speeds, episodes and seed, so every episode meets the scenario DWA met.
#   nice -n 5 .venv/bin/python -m arena_eval.suite --suite params/suite_mpc_teb_quick.yaml --out results/mpc_teb_quick --jobs 1 > results/mpc_teb_quick.log 2>&1
suite:
  ros__parameters:
    maps: [office, empty]
    obstacles: [5, 10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [mpc, teb]
    episodes: 20
    seed: 1
    waypoint_mode: spatial_horizon
