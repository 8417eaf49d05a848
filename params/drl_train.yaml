# Training config of the ARENA DRL agent: python -m arena_planners.drl.train --config params/drl_train.yaml --out runs/NAME
# Sections are ROS-style (name: {ros__parameters: {...}}); every key is checked (arena_planners/drl/train.py).
train:
  ros__parameters:
    seed: 0
    checkpoint_every: 20        # PPO updates between checkpoints (all worlds restart there: exact --resume)
    torch_threads: 1
    plot_every: 20
    network_fc_size: 128        # two fully connected layers
    network_memory_size: 64     # GRU hidden size
    network_log_std_init: -0.5
    snapshot_every: 0           # PPO updates between kept copies of the policy (runs/NAME/snapshots/; the last update too); 0: none
    init_from: ""               # a model file to start from (fine-tuning); empty: random weights
ppo:
  ros__parameters:
    gamma: 0.9                  # paper
    gae_lambda: 0.95            # paper
    learning_rate: 0.00025      # paper
    anneal_lr: false
    adam_eps: 0.00001
    clip_coef: 0.2              # paper
    clip_vloss: true
    max_grad_norm: 0.5          # paper
    num_worlds: 64              # the paper's batch size 64, read as 64 parallel worlds
    rollout_steps: 128
    minibatch_size: 2048
    sequence_length: 16         # GRU training sequences (BPTT length)
    update_epochs: 4
    ent_coef: 0.0
    vf_coef: 0.5
    norm_adv: true
    target_kl: 0.0
    total_steps: 20000000
env:
  ros__parameters:
    scan_size: 344              # paper: 360 beams down-sampled to 344 (min per bin)
    subgoal: waypoint           # intermediate planner (spatial horizon + A*), as at deployment
    timeout_s: 60.0
    collision_ends: true
    goal_distance_min: 3.0
    goal_distance_max: 10.0
    world_episodes: 1           # a new random world every episode
    obstacle_radius: [0.2, 0.3]
    lane_fraction: 0.5          # half the obstacles go back and forth on lanes along/across the start-goal line
    lane_length: [3.0, 8.0]     # m
    sim_threads: 0               # 0: the simulator picks (threads for >= 8 worlds each)
reward:
  ros__parameters:
    success: 15.0
    collision: -10.0
    danger: -0.15
    safe_clearance: 0.1         # m from the robot's disc (params/robot.yaml radius) to a scan hit; the paper gives no d_safe
    progress_gain: 0.25
    regress_gain: 0.4
    move: -0.01
    still_distance: 0.001
    time: 0.0                    # reward every step (not in the paper); < 0 makes waiting cost
    timeout: 0.0                 # reward when the time limit ends an episode (not in the paper); < 0: waiting out the clock costs
curriculum:
  ros__parameters:
    stage_obstacles: [0, 2, 4, 6, 8, 10, 12]
    stage_speeds: [0.0, 0.1, 0.15, 0.2, 0.25, 0.3, 0.3]
    stage_boxes: [0, 1, 2, 3, 4, 4, 5]
    stage_walls: [0, 2, 4, 5, 5, 5, 5]           # most interior walls (stage 0: an empty room)
    start_stage: 0
    window: 200
    up_threshold: 0.85
    down_threshold: 0.5
worlds:
  ros__parameters:
    size: 12.0
    resolution: 0.05
    border: 0.15
    walls_min: 0
    walls_max: 5
    wall_length: [2.0, 7.0]
    wall_thickness: 0.15
    door_probability: 0.6
    door_width: [1.2, 2.0]
    box_size: [0.3, 1.2]
    corridor_probability: 0.0   # share of corridor worlds (a corridor with rooms on both sides, lanes along it)
    corridor_width: [2.0, 3.2]
