# Simulator node (arena_sim/node.py), node section `simulator`: the node's own keys. The
# core's keys (mode evaluation|training, timeout_s, goal_radius, ...) are in
# params/simulator.yaml under the same node name; pass both files with --params-file.
# The launcher (arena_sim.bringup) sets the episode options and the lists below.
simulator:
  ros__parameters:
    mode: lockstep            # lockstep | real_time
    real_time_factor: 1.0     # real time: sim seconds per wall second
    cmd_timeout: 0.5          # real time: a command older than this (sim s) becomes a stop
    lockstep_stall_s: 60.0    # wall s without an answer before the suite stops with an error
    resend_s: 1.0             # lockstep: re-send a step after this many wall s without an answer
    expect_cmd_publisher: true  # start only once /cmd_vel has a publisher
    executor: events          # events (rclpy's C++ EventsExecutor, ~2x faster) | single
    # reset_services: [/global_planner/reset, /waypoint_generator/reset, /local_planner/reset]
    # expect_nodes: [global_planner, waypoint_generator, local_planner, evaluator]
    #   (rclpy cannot type an empty list: leave a list out instead of writing [])
    episodes: 20
    seed: 1                   # suite seed: episode k uses SeedSequence([seed, cell_index, k])
    cell_index: 0
    map: office               # shipped map name or map_server YAML path
    scenario: ""              # scenario YAML; empty: the map's obstacles_<N>.yaml, else random
    obstacles: -1             # -1: the scenario's count (10 without a scenario)
    speed: -1.0               # m/s; -1: the scenario's (0.2 without a scenario)
