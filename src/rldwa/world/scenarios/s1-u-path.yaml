# Paper scenario 1 (Figure 3a/b): a wide U-shaped path.
# A 13 m x 8 m flat whose middle is filled by a partition block (a kitchen island run into
# the east wall): the person walks west along the ~3.4 m wide south corridor, turns around the
# block's free west end and walks back east along the north corridor. Furniture stays against
# the outer walls, >= 1 m from the route.
name: s1-u-path
description: wide U-shaped path around a central partition block (13 x 8 m flat)
map:
  size: [13.0, 8.0]
  resolution: 0.05
  origin: [0.0, 0.0]
  obstacles:
    # outer walls, 0.12 m thick
    - {wall: [[0.06, 0.06], [12.94, 0.06]], thickness: 0.12}
    - {wall: [[12.94, 0.06], [12.94, 7.94]], thickness: 0.12}
    - {wall: [[12.94, 7.94], [0.06, 7.94]], thickness: 0.12}
    - {wall: [[0.06, 7.94], [0.06, 0.06]], thickness: 0.12}
    # the central block the U goes around (attached to the east wall)
    - {rect: [3.8, 3.5, 12.9, 4.5]}
    # furniture along the walls
    - {rect: [5.0, 0.12, 7.0, 0.6]}     # sideboard, south wall
    - {rect: [9.0, 0.12, 10.2, 0.7]}    # cabinet, south wall
    - {rect: [6.0, 7.4, 8.6, 7.88]}     # bookshelf, north wall
    - {rect: [0.12, 5.6, 0.6, 7.0]}     # shelf, west wall
    - {circle: [0.55, 0.55, 0.3]}       # plant, south-west corner
    - {circle: [12.4, 7.4, 0.3]}        # plant, north-east corner
    - {circle: [5.2, 4.9, 0.25]}        # stool beside the block, north side
unknown_is_obstacle: true
robot: {start: [12.3, 1.9, 3.141593]}
person:
  route:
    - [10.8, 1.9]
    - [3.6, 1.8]
    - [2.2, 2.6]
    - [1.9, 4.0]
    - [2.3, 5.4]
    - [3.6, 6.2]
    - [11.2, 6.2]
  speed: 0.5
  pauses: [{at: 3, seconds: 2.0}]
  start_delay: 1.0
duration: 60
