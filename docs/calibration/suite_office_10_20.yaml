# Calibration of the paper-style scenarios (issue 13) with the conventional planners only,
# on calibration seed 100 (never a tuning or final seed):
#   python -m arena_eval.suite --suite docs/calibration/suite_calibration.yaml --out docs/results/calibration/iter2 --jobs 1
suite:
  ros__parameters:
    maps: [office]
    obstacles: [10, 20]
    speeds: [0.1, 0.2, 0.3]
    planners: [dwa, mpc, teb]
    episodes: 6
    seed: 100
    waypoint_mode: ""
