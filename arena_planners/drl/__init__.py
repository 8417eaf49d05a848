"""ARENA: the DRL local planner (actor-critic with GRU memory, trained by PPO with a curriculum).

network.py (the model), observation.py and reward.py (what the agent sees and gets),
subgoals.py (the waypoint rule batched for training), ppo.py, train.py (the training command),
planner.py (the deployable ``drl`` local planner) and models/ (the shipped model). The training
environment, its worlds and the curriculum, which every learned planner shares, are in
arena_planners.training.
"""
