# Paper pattern (office, 5): five obstacles approach the robot from the side. The robot
# goes from the bottom-left room through the horizontal corridor into the top-right room
# (about 28 m along the path); the obstacles wait until the robot comes near, then cross
# its way out of the side corridors and doors.
name: office_obstacles_5
start: [2.5, 7.0, 1.5708]
goal: [17.0, 22.0]
obstacles:
  - count: 1   # down the north corridor across the crossing
    radius: [0.2, 0.3]
    speed: 0.3
    motion: waypoints
    waypoints: [[12.0, 18.0], [12.0, 12.5], [12.0, 3.0]]
    mode: yoyo
    trigger: {position: [6.0, 12.5], range: 2.5}
    jitter: 0.3
  - count: 1   # up the south corridor across the crossing
    radius: [0.2, 0.3]
    speed: 0.3
    motion: waypoints
    waypoints: [[13.0, 6.0], [13.0, 12.5], [13.0, 22.0]]
    mode: yoyo
    trigger: {position: [7.0, 12.5], range: 2.5}
    jitter: 0.3
  - count: 1   # out of the top-right room's door into the corridor
    radius: [0.2, 0.3]
    speed: 0.3
    motion: waypoints
    waypoints: [[16.7, 17.0], [16.7, 11.7]]
    mode: yoyo
    trigger: {position: obstacle, range: 4.0}
    jitter: 0.3
  - count: 1   # out of the bottom-left east room's door into the corridor
    radius: [0.2, 0.3]
    speed: 0.3
    motion: waypoints
    waypoints: [[8.7, 7.0], [8.7, 13.3]]
    mode: yoyo
    trigger: {position: obstacle, range: 4.0}
    jitter: 0.3
  - count: 1   # out of the bottom-right room, up the south corridor
    radius: [0.2, 0.3]
    speed: 0.3
    motion: waypoints
    waypoints: [[18.0, 8.7], [12.5, 8.7], [12.5, 13.3]]
    mode: yoyo
    trigger: {position: [9.0, 12.5], range: 2.5}
    jitter: 0.3
