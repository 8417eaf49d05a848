# Evaluator node (arena_eval/node.py): /arena/events -> out_dir/episodes.csv, summary.csv,
# trajectories/. The launcher sets out_dir and the cell (planner, map, obstacles, speed,
# seed) to what it runs.
evaluator:
  ros__parameters:
    out_dir: results       # results directory
    resume: false          # continue the run in out_dir, skipping finished episodes
    planner: dwa           # local planner name the rows are filed under
    map: office            # shipped map name or map YAML path, as given to the launcher
    obstacles: 10          # dynamic obstacles of the cell
    speed: 0.2             # obstacle speed of the cell [m/s]
    seed: 1                # suite seed
