# Paper pattern (office, 10): ten obstacles cross horizontally along the corridor the robot
# must use, blocking it. Each group is spread evenly along its route; the route is shifted
# by up to `jitter` m per episode.
name: office_obstacles_10
start: [2.5, 7.0, 1.5708]
goal: [17.0, 22.0]
obstacles:
- count: 4
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [1.0, 11.7]
  - [24.0, 11.7]
  mode: yoyo
  jitter: 0.25
- count: 3
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [1.0, 12.5]
  - [24.0, 12.5]
  mode: yoyo
  jitter: 0.25
- count: 3
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [1.0, 13.3]
  - [24.0, 13.3]
  mode: yoyo
  jitter: 0.25
