# Home scenario (issue #10): two other people cross between the robot and the person.
# A 10 m x 6 m open-plan room. The person walks east along y = 3; while the robot follows ~1 m
# behind, one walker crosses southward at x = 5.5 and another northward at x = 6.5, each
# passing between the robot and the person (timed for a 0.5 m/s person, start delay 1 s).
name: h3-crossing
description: two other people cross between the robot and the person it follows (10 x 6 m)
map:
  size: [10.0, 6.0]
  resolution: 0.05
  origin: [0.0, 0.0]
  obstacles:
    - {wall: [[0.06, 0.06], [9.94, 0.06]], thickness: 0.12}
    - {wall: [[9.94, 0.06], [9.94, 5.94]], thickness: 0.12}
    - {wall: [[9.94, 5.94], [0.06, 5.94]], thickness: 0.12}
    - {wall: [[0.06, 5.94], [0.06, 0.06]], thickness: 0.12}
    - {rect: [0.12, 0.12, 1.2, 0.6]}      # sideboard, south-west
    - {circle: [9.4, 5.4, 0.3]}           # plant, north-east corner
unknown_is_obstacle: true
robot: {start: [1.5, 3.0, 0.0]}
person:
  route:
    - [3.0, 3.0]
    - [8.5, 3.0]
    - [8.5, 4.8]
  speed: 0.5
  start_delay: 1.0
others:
  - {route: [[5.5, 5.5], [5.5, 0.6]], speed: 0.6, start_delay: 2.8}
  - {route: [[6.5, 0.6], [6.5, 5.5]], speed: 0.5, start_delay: 4.0}
duration: 35
