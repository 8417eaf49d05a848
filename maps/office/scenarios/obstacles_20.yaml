# Paper pattern (office, 20): twenty obstacles cross horizontally: thirteen along the
# corridor, three in the start room and four in the goal room, across the robot's way.
name: office_obstacles_20
start: [2.5, 7.0, 1.5708]
goal: [17.0, 22.0]
obstacles:
- count: 5
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [1.0, 11.7]
  - [24.0, 11.7]
  mode: yoyo
  jitter: 0.25
- count: 4
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [1.0, 12.5]
  - [24.0, 12.5]
  mode: yoyo
  jitter: 0.25
- count: 4
  radius: [0.2, 0.3]
  speed: 0.3
  motion: waypoints
  waypoints:
  - [1.0, 13.3]
  - [24.0, 13.3]
  mode: yoyo
  jitter: 0.25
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
