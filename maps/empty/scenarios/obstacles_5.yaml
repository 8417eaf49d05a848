# Paper pattern (empty, 5): five obstacles cross the robot's path (bottom to top, 20 m)
# at random: each route is shifted by up to 2.5 m in x and y per episode.
# Each obstacle starts at a random point of its route (phase: random), so slow ones meet the
# robot's way too.
name: empty_obstacles_5
start: [12.5, 2.5, 1.5708]
goal: [12.5, 22.5]
obstacles:
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [6.5, 6.0]
  - [18.5, 6.0]
  mode: yoyo
  jitter: 2.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [6.5, 9.5]
  - [18.5, 9.5]
  mode: yoyo
  jitter: 2.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [6.5, 13.0]
  - [18.5, 13.0]
  mode: yoyo
  jitter: 2.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [6.5, 16.5]
  - [18.5, 16.5]
  mode: yoyo
  jitter: 2.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [6.5, 20.0]
  - [18.5, 20.0]
  mode: yoyo
  jitter: 2.5
  phase: random
