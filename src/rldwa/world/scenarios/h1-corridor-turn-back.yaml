# Home scenario (issue #10): the person turns back in a corridor and walks at the robot.
# A 14 m x 1.8 m hallway (1.56 m between the walls): too narrow to pass the person at 0.8 m,
# so the robot following ~1 m behind must back away while the person walks back.
name: h1-corridor-turn-back
description: the person turns back in a 1.56 m wide corridor and walks back toward the robot
map:
  size: [14.0, 1.8]
  resolution: 0.05
  origin: [0.0, 0.0]
  obstacles:
    - {wall: [[0.06, 0.06], [13.94, 0.06]], thickness: 0.12}
    - {wall: [[13.94, 0.06], [13.94, 1.74]], thickness: 0.12}
    - {wall: [[13.94, 1.74], [0.06, 1.74]], thickness: 0.12}
    - {wall: [[0.06, 1.74], [0.06, 0.06]], thickness: 0.12}
unknown_is_obstacle: true
robot: {start: [1.2, 0.9, 0.0]}
person:
  route:
    - [2.6, 0.9]
    - [10.5, 0.9]
    - [5.0, 0.9]
  speed: 0.5
  pauses: [{at: 1, seconds: 1.0}]
  start_delay: 1.0
duration: 45
