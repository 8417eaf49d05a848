# CADRL local planner (arena_planners/cadrl/planner.py), hosted by the generic local-planner node.
# It reads /obstacles (the other agents), not /scan; robot limits come from params/robot.yaml,
# the network (agent slots, sensing range) from the model file.
local_planner:
  ros__parameters:
    planner: cadrl
    model_path: ""      # empty: the shipped model arena_planners/cadrl/models/cadrl.pt
    num_threads: 1      # torch threads (fixed, so results do not depend on the machine's load)
