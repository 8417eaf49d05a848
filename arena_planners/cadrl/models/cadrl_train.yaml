train:
  ros__parameters:
    seed: 20261218
    checkpoint_every: 20
    torch_threads: 1
    plot_every: 20
    network: cadrl
    network_fc_size: 128
    network_memory_size: 64
    network_log_std_init: -0.5
    snapshot_every: 120
    init_from: ''
ppo:
  ros__parameters:
    gamma: 0.99
    gae_lambda: 0.95
    learning_rate: 0.001
    anneal_lr: true
    adam_eps: 1.0e-05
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
    total_steps: 10000000
env:
  ros__parameters:
    scan_size: 344
    subgoal: waypoint
    timeout_s: 60.0
    collision_ends: true
    goal_distance_min: 3.0
    goal_distance_max: 10.0
    world_episodes: 1
    obstacle_radius:
    - 0.2
    - 0.3
    lane_fraction: 0.5
    lane_length:
    - 3.0
    - 8.0
    sparse_fraction: 0.3
    sim_threads: 0
    observation: agents
    max_agents: 20
    sense_range: 6.0
reward:
  ros__parameters:
    success: 15.0
    collision: -10.0
    danger: -0.15
    safe_clearance: 0.2
    progress_gain: 0.25
    regress_gain: 0.4
    move: -0.01
    still_distance: 0.001
    time: 0.0
    timeout: 0.0
curriculum:
  ros__parameters:
    stage_obstacles:
    - 0
    - 2
    - 4
    - 6
    - 8
    - 10
    - 12
    stage_speeds:
    - 0.2
    - 0.2
    - 0.2
    - 0.2
    - 0.2
    - 0.2
    - 0.2
    stage_boxes:
    - 0
    - 0
    - 0
    - 0
    - 0
    - 0
    - 0
    stage_walls:
    - 0
    - 0
    - 0
    - 0
    - 0
    - 0
    - 0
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
    wall_length:
    - 2.0
    - 7.0
    wall_thickness: 0.15
    door_probability: 0.6
    door_width:
    - 1.2
    - 2.0
    box_size:
    - 0.3
    - 1.2
    corridor_probability: 0.0
    corridor_width:
    - 2.0
    - 3.2
