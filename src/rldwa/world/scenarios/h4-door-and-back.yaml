# Home scenario (issue #10): the person leaves through a door, waits out of sight, comes back.
# Two rooms (6 x 5 m and 5 x 5 m) joined by a 1 m door at x = 6. The person walks through the
# door, turns north behind the partition wall, stands 6 s, then walks back into the first
# room. The robot loses sight of them behind the wall unless it follows through the door.
name: h4-door-and-back
description: the person leaves through a door, waits out of sight in the next room and comes back
map:
  size: [11.0, 5.0]
  resolution: 0.05
  origin: [0.0, 0.0]
  obstacles:
    - {wall: [[0.06, 0.06], [10.94, 0.06]], thickness: 0.12}
    - {wall: [[10.94, 0.06], [10.94, 4.94]], thickness: 0.12}
    - {wall: [[10.94, 4.94], [0.06, 4.94]], thickness: 0.12}
    - {wall: [[0.06, 4.94], [0.06, 0.06]], thickness: 0.12}
    # the partition wall with a 1 m door at y = 2.0 .. 3.0
    - {wall: [[6.0, 0.06], [6.0, 2.0]], thickness: 0.12}
    - {wall: [[6.0, 3.0], [6.0, 4.94]], thickness: 0.12}
    - {rect: [0.12, 4.3, 2.0, 4.88]}      # shelf, north wall of room 1
    - {rect: [9.5, 0.12, 10.88, 1.0]}     # cabinet, room 2
unknown_is_obstacle: true
robot: {start: [1.5, 2.5, 0.0]}
person:
  route:
    - [3.0, 2.5]
    - [7.2, 2.5]
    - [7.2, 4.2]
    - [7.2, 2.5]
    - [3.0, 2.5]
    - [2.0, 1.2]
  speed: 0.5
  pauses: [{at: 2, seconds: 6.0}]
  start_delay: 1.0
duration: 60
