# Paper pattern (empty, 10): ten obstacles cross horizontally, one per lane, across the
# robot's path from bottom to top (20 m).
# Each obstacle starts at a random point of its route (phase: random), so slow ones meet the
# robot's way too.
name: empty_obstacles_10
start: [12.5, 2.5, 1.5708]
goal: [12.5, 22.5]
obstacles:
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [3.0, 5.0]
  - [22.0, 5.0]
  mode: yoyo
  jitter: 0.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [3.0, 6.67]
  - [22.0, 6.67]
  mode: yoyo
  jitter: 0.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [3.0, 8.33]
  - [22.0, 8.33]
  mode: yoyo
  jitter: 0.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [3.0, 10.0]
  - [22.0, 10.0]
  mode: yoyo
  jitter: 0.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [3.0, 11.67]
  - [22.0, 11.67]
  mode: yoyo
  jitter: 0.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [3.0, 13.33]
  - [22.0, 13.33]
  mode: yoyo
  jitter: 0.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [3.0, 15.0]
  - [22.0, 15.0]
  mode: yoyo
  jitter: 0.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [3.0, 16.67]
  - [22.0, 16.67]
  mode: yoyo
  jitter: 0.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [3.0, 18.33]
  - [22.0, 18.33]
  mode: yoyo
  jitter: 0.5
  phase: random
- count: 1
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [3.0, 20.0]
  - [22.0, 20.0]
  mode: yoyo
  jitter: 0.5
  phase: random
