# Paper scenario 4 (Figure 3g/h): a high 90-degree wall to be circumnavigated.
# A 12 m x 9 m flat with a free-standing L-shaped wall (0.15 m thick, high enough to block the
# camera): legs (3.0, 3.0)-(8.5, 3.0) and (8.5, 3.0)-(8.5, 7.0). The person walks east along
# the south leg, turns north around the outer corner, walks up the east side, goes around the
# free end of the north leg and comes back south-west inside the L: from behind the corner the
# wall hides them until the robot rounds it too.
name: s4-wall
description: high L-shaped (90-degree) wall walked around, hiding the person (12 x 9 m flat)
map:
  size: [12.0, 9.0]
  resolution: 0.05
  origin: [0.0, 0.0]
  obstacles:
    # outer walls
    - {wall: [[0.06, 0.06], [11.94, 0.06]], thickness: 0.12}
    - {wall: [[11.94, 0.06], [11.94, 8.94]], thickness: 0.12}
    - {wall: [[11.94, 8.94], [0.06, 8.94]], thickness: 0.12}
    - {wall: [[0.06, 8.94], [0.06, 0.06]], thickness: 0.12}
    # the L-shaped wall
    - {wall: [[3.0, 3.0], [8.5, 3.0]], thickness: 0.15}
    - {wall: [[8.5, 3.0], [8.5, 7.0]], thickness: 0.15}
    # furniture
    - {circle: [5.0, 6.0, 0.5]}           # round table inside the L
    - {rect: [4.0, 0.12, 6.0, 0.7]}       # sofa, south wall
    - {rect: [11.3, 3.5, 11.88, 5.5]}     # cabinet, east wall
    - {rect: [0.12, 5.0, 0.6, 7.0]}       # shelf, west wall
    - {circle: [11.4, 8.4, 0.3]}          # plant
    - {rect: [1.2, 8.3, 3.2, 8.88]}       # desk, north wall
unknown_is_obstacle: true
robot: {start: [0.75, 1.6, 0.0]}
person:
  route:
    - [2.25, 1.6]
    - [9.0, 1.6]
    - [9.8, 2.4]
    - [9.8, 7.0]
    - [9.3, 7.95]
    - [7.9, 7.95]
    - [7.4, 7.3]
    - [7.4, 4.5]
    - [6.5, 4.0]
    - [4.0, 4.0]
  speed: 0.5
  pauses: [{at: 3, seconds: 2.0}]
duration: 65
