# Training config of CADRL: python -m arena_planners.drl.train --config params/cadrl_train.yaml --out runs/NAME
# The same trainer, environment, curriculum and worlds as ARENA (params/drl_train.yaml); CADRL sees
# the other agents (env.observation: agents), not the lidar, and is trained at one obstacle speed,
# 0.2 m/s, as the paper notes. Its worlds hold no walls or boxes: CADRL "does not consider static
# obstacles"; it meets them only through the subgoals of the global path.
train:
  ros__parameters:
    network: cadrl
    seed: 20261218
    checkpoint_every: 20
    torch_threads: 1
    plot_every: 20
    network_fc_size: 128        # two fully connected layers
    network_memory_size: 64     # GRU hidden size of the agent reader
    network_log_std_init: -0.5
    snapshot_every: 120          # about 1 M env steps between kept policies (checkpoint choice on tuning seeds)
    init_from: ""
ppo:
  ros__parameters:
    gamma: 0.99                 # as the shipped ARENA model (docs/experiments/drl_burger.yaml)
    gae_lambda: 0.95
    learning_rate: 0.001
    anneal_lr: true
    adam_eps: 0.00001
    clip_coef: 0.2
    clip_vloss: true
    max_grad_norm: 0.5
    num_worlds: 64
    rollout_steps: 128
    minibatch_size: 2048
    sequence_length: 16
    update_epochs: 4
    ent_coef: 0.0
    vf_coef: 0.5
    norm_adv: true
    target_kl: 0.0
    total_steps: 10000000        # about 45 min here (the shipped run: 15 M cut to 10 M at 6.4 M, models/HISTORY.md)
env:
  ros__parameters:
    observation: agents
    max_agents: 20
    sense_range: 6.0
    subgoal: waypoint           # the intermediate planner's subgoal, as at deployment
    timeout_s: 60.0
    collision_ends: true
    goal_distance_min: 3.0
    goal_distance_max: 10.0
    world_episodes: 1
    obstacle_radius: [0.2, 0.3]
    lane_fraction: 0.5
    lane_length: [3.0, 8.0]
    sparse_fraction: 0.3        # 3 in 10 episodes have 0 to the stage's count: without, the late policy forgot how to
                                # follow a subgoal with no agent in sight (models/HISTORY.md)
    sim_threads: 0
reward:
  ros__parameters:
    success: 15.0
    collision: -10.0
    danger: -0.15
    safe_clearance: 0.2         # m between the robot's disc and the nearest agent's (GA3C-CADRL: 0.2 m)
    progress_gain: 0.25
    regress_gain: 0.4
    move: -0.01
    still_distance: 0.001
    time: 0.0
    timeout: 0.0
curriculum:
  ros__parameters:
    stage_obstacles: [0, 2, 4, 6, 8, 10, 12]
    stage_speeds: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2]   # one obstacle speed, as the paper's CADRL
    stage_boxes: [0, 0, 0, 0, 0, 0, 0]
    stage_walls: [0, 0, 0, 0, 0, 0, 0]
    start_stage: 0
    window: 200
    up_threshold: 0.75
    down_threshold: 0.5
worlds:
  ros__parameters:
    size: 12.0
    resolution: 0.05
    border: 0.15
    walls_min: 0
    walls_max: 0
    wall_length: [2.0, 7.0]
    wall_thickness: 0.15
    door_probability: 0.6
    door_width: [1.2, 2.0]
    box_size: [0.3, 1.2]
    corridor_probability: 0.0
    corridor_width: [2.0, 3.2]
