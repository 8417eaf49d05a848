# ARENA DRL local planner (arena_planners/drl/planner.py), hosted by the generic local-planner node.
# Robot limits come from params/robot.yaml; the network and its input size from the model file.
local_planner:
  ros__parameters:
    planner: drl
    model_path: ""      # empty: the shipped model arena_planners/drl/models/arena_drl.pt
    scan_size: 0        # 0: as the model says (the shipped model: 344 = the paper's down-sampled scan)
    num_threads: 1      # torch threads (fixed, so results do not depend on the machine's load)
