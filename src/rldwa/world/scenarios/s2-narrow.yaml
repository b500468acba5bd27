# Paper scenario 2 (Figure 3c/d): narrow passages through obstacles.
# A 12 m x 8 m flat crossed by four partitions, each with one ~1 m gap (just wide enough for
# the 0.44 m robot with its inflation): a doorway in wall A (x = 3.5), a gap between two
# cabinets run into the walls, a doorway in wall B (x = 7.5) and a gap between a dining table
# and a sideboard. The person zigzags through the four gaps, walking their centre lines
# (0.5 m from either side).
name: s2-narrow
description: four ~1 m passages between walls and furniture, zigzag route (12 x 8 m flat)
map:
  size: [12.0, 8.0]
  resolution: 0.05
  origin: [0.0, 0.0]
  obstacles:
    # outer walls
    - {wall: [[0.06, 0.06], [11.94, 0.06]], thickness: 0.12}
    - {wall: [[11.94, 0.06], [11.94, 7.94]], thickness: 0.12}
    - {wall: [[11.94, 7.94], [0.06, 7.94]], thickness: 0.12}
    - {wall: [[0.06, 7.94], [0.06, 0.06]], thickness: 0.12}
    # wall A (x = 3.5) with a 1.0 m doorway y in [5.5, 6.5] (segments end 0.05 m short: caps)
    - {wall: [[3.5, 0.12], [3.5, 5.45]], thickness: 0.1}
    - {wall: [[3.5, 6.55], [3.5, 7.88]], thickness: 0.1}
    # two cabinets across the middle room, 1.0 m gap x in [5.0, 6.0]
    - {rect: [3.55, 3.5, 5.0, 4.3]}
    - {rect: [6.0, 3.5, 7.45, 4.3]}
    # wall B (x = 7.5) with a 0.95 m doorway y in [1.55, 2.5]
    - {wall: [[7.5, 0.12], [7.5, 1.5]], thickness: 0.1}
    - {wall: [[7.5, 2.55], [7.5, 7.88]], thickness: 0.1}
    # dining table and sideboard across the east room, 1.0 m gap x in [9.0, 10.0]
    - {rect: [7.55, 4.2, 9.0, 4.8]}
    - {rect: [10.0, 4.2, 11.88, 4.8]}
    # chairs and furniture elsewhere
    - {circle: [8.1, 5.25, 0.22]}
    - {circle: [8.1, 3.75, 0.22]}
    - {rect: [0.12, 3.2, 0.6, 4.6]}      # shelf, west room
    - {rect: [2.4, 7.3, 3.45, 7.88]}     # desk, west room
    - {circle: [0.55, 7.4, 0.3]}         # plant
    - {rect: [4.2, 0.12, 6.6, 0.6]}      # sofa, middle room
    - {rect: [10.6, 0.12, 11.88, 1.0]}   # cabinet, east room
unknown_is_obstacle: true
robot: {start: [1.45, 0.75, 1.5708]}
person:
  route:
    - [1.5, 2.25]
    - [1.8, 5.2]
    - [2.5, 6.0]
    - [4.7, 6.0]
    - [5.5, 5.2]
    - [5.5, 2.8]
    - [6.3, 2.05]
    - [8.7, 2.0]
    - [9.5, 2.8]
    - [9.5, 6.0]
    - [10.8, 6.7]
  speed: 0.5
  pauses: [{at: 5, seconds: 2.0}]
duration: 70
