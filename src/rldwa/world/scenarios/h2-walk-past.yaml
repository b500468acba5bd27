# Home scenario (issue #10): the person walks straight at the robot and past it.
# An 8 m x 5 m living room; the robot starts facing the person, who walks toward it on a line
# through its start, past it and on to the far wall: the robot must step aside, then follow.
name: h2-walk-past
description: the person walks head-on at the robot and past it (8 x 5 m room)
map:
  size: [8.0, 5.0]
  resolution: 0.05
  origin: [0.0, 0.0]
  obstacles:
    - {wall: [[0.06, 0.06], [7.94, 0.06]], thickness: 0.12}
    - {wall: [[7.94, 0.06], [7.94, 4.94]], thickness: 0.12}
    - {wall: [[7.94, 4.94], [0.06, 4.94]], thickness: 0.12}
    - {wall: [[0.06, 4.94], [0.06, 0.06]], thickness: 0.12}
    - {rect: [3.0, 4.3, 5.0, 4.88]}     # sideboard, north wall
    - {circle: [0.6, 0.6, 0.3]}         # plant, south-west corner
unknown_is_obstacle: true
robot: {start: [4.6, 2.5, 3.141593]}
person:
  route:
    - [2.0, 2.5]
    - [7.2, 2.5]
    - [7.2, 1.0]
  speed: 0.5
  start_delay: 1.0
duration: 40
