"""ARENA: the DRL local planner (actor-critic with GRU memory, trained by PPO with a curriculum).

network.py (the model), observation.py and reward.py (what the agent sees and gets),
worlds.py (random training worlds), curriculum.py, ppo.py, train.py (the training command),
planner.py (the deployable ``drl`` local planner) and models/ (the shipped model).
"""
