# What-if, not one of the shipped patterns: office 20, the corridor's obstacles on two lanes near the walls,
# leaving the middle (1.5 m between lane centres) to the robot. Run with
#   python -m arena_eval.run --map office --scenario docs/experiments/office_20_two_lanes.yaml --speed 0.3 --planner drl --episodes 40 --seed 1
# (13 Dec 2026, 40 episodes, seed 1: drl 0 %, dwa 0 % success; the shipped pattern at 20/0.3 on the grid: 0 % for every planner).
name: office_obstacles_20_two_lanes
start: [2.5, 7.0, 1.5708]
goal: [17.0, 22.0]
obstacles:
- count: 7
  radius: &id001 [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [1.0, 11.75]
  - [24.0, 11.75]
  mode: yoyo
  jitter: 0.1
- count: 6
  radius: *id001
  speed: 0.3
  motion: waypoints
  waypoints:
  - [1.0, 13.25]
  - [24.0, 13.25]
  mode: yoyo
  jitter: 0.1
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [0.8, 8.0]
  - [4.8, 8.0]
  mode: yoyo
  jitter: 0.3
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [0.8, 9.0]
  - [4.8, 9.0]
  mode: yoyo
  jitter: 0.3
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [0.8, 10.0]
  - [4.8, 10.0]
  mode: yoyo
  jitter: 0.3
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [14.6, 15.5]
  - [18.9, 15.5]
  mode: yoyo
  jitter: 0.3
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [14.6, 17.0]
  - [18.9, 17.0]
  mode: yoyo
  jitter: 0.3
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [14.6, 21.2]
  - [18.9, 21.2]
  mode: yoyo
  jitter: 0.3
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [14.6, 23.2]
  - [18.9, 23.2]
  mode: yoyo
  jitter: 0.3
