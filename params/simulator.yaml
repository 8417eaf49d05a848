# Simulator core (arena_sim.simulation.SimParams). The ROS node's own keys live in
# params/simulator_node.yaml.
simulator:
  ros__parameters:
    mode: evaluation              # evaluation | training (a collision ends the episode)
    timeout_s: 180.0              # s, episode time limit
    goal_radius: 0.3              # m, goal reached when the robot centre is this close
    contact_release: 0.05         # m, a contact ends only when the gap exceeds this
    obstacle_wander_range: 8.0    # m, random obstacles pick targets within this half-size
    obstacle_start_clearance: 1.0 # m, random obstacles spawn at least this far from the start
    record_trajectory: true       # keep the per-step trajectory for episode_end
