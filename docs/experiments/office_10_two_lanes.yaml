# What-if, not one of the shipped patterns: office 10, the corridor's obstacles on two lanes near the walls,
# leaving the middle (1.5 m between lane centres) to the robot. Run with
#   python -m arena_eval.run --map office --scenario docs/experiments/office_10_two_lanes.yaml --speed 0.2 --planner drl --episodes 40 --seed 1
# (13 Dec 2026, 40 episodes, seed 1: drl 17.5 %, dwa 27.5 % success; the shipped three lanes, on the grid: drl 65 %, dwa 35 %).
name: office_obstacles_10_two_lanes
start: [2.5, 7.0, 1.5708]
goal: [17.0, 22.0]
obstacles:
- count: 5
  radius: &id001 [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [1.0, 11.75]
  - [24.0, 11.75]
  mode: yoyo
  jitter: 0.1
- count: 5
  radius: *id001
  speed: 0.3
  motion: waypoints
  waypoints:
  - [1.0, 13.25]
  - [24.0, 13.25]
  mode: yoyo
  jitter: 0.1
