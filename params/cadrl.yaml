# CADRL local planner (arena_planners/cadrl/planner.py), hosted by the generic local-planner node.
# It reads /obstacles (the other agents); /scan only to tell which of them are in sight (hide_occluded);
# robot limits come from params/robot.yaml, the network (agent slots, sensing range) from the model file.
local_planner:
  ros__parameters:
    planner: cadrl
    model_path: ""      # empty: the shipped model arena_planners/cadrl/models/cadrl.pt
    num_threads: 1      # torch threads (fixed, so results do not depend on the machine's load)
    plan_tolerance: 0.05  # m: steer at the farthest local-plan vertex whose straight line stays this close to the
                          # plan (below the A* inflation margin, 0.15 m, so the line keeps clear of walls); 0: the subgoal
    hide_occluded: true   # see only the agents some lidar beam reaches, as a detector on the robot would
