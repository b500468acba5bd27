# Paper scenario 3 (Figure 3e/f): many obstacles and possible paths.
# A 12 m x 9 m open-plan living and dining room furnished with islands in three rows (sofa,
# coffee table, armchairs, dining table and chair, cabinet, round table, desk, plants) so that
# aisles of 1.0-1.7 m connect everywhere and many paths lead from any point to any other. The
# person weaves through the aisles in a long serpentine, >= 0.55 m from every piece.
name: s3-clutter
description: cluttered open-plan living room, furniture islands with many aisles (12 x 9 m flat)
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
    # row 1 (y ~ 2.2)
    - {rect: [2.0, 1.8, 4.0, 2.6]}        # sofa
    - {circle: [6.0, 2.2, 0.4]}           # coffee table
    - {rect: [8.0, 1.8, 8.8, 2.6]}        # armchair
    - {circle: [10.6, 2.2, 0.3]}          # plant
    # row 2 (y ~ 4.5)
    - {circle: [1.6, 4.5, 0.35]}          # side table
    - {circle: [3.15, 4.5, 0.2]}          # chair
    - {rect: [3.5, 4.0, 5.3, 5.0]}        # dining table
    - {rect: [7.0, 4.1, 7.8, 4.9]}        # cabinet
    - {circle: [9.6, 4.5, 0.45]}          # round table
    # row 3 (y ~ 6.8)
    - {rect: [2.2, 6.4, 3.4, 7.2]}        # armchairs
    - {circle: [5.6, 6.8, 0.35]}          # plant
    - {rect: [7.6, 6.4, 9.2, 7.0]}        # desk
    - {circle: [10.8, 6.8, 0.3]}          # lamp
    # along the walls
    - {rect: [3.0, 0.12, 4.6, 0.5]}       # low shelf, south wall
    - {rect: [11.5, 5.5, 11.88, 7.0]}     # TV unit, east wall
    - {rect: [10.6, 8.3, 11.88, 8.88]}    # counter, north wall
    - {rect: [4.5, 8.45, 6.5, 8.88]}      # bookshelf, north wall
unknown_is_obstacle: true
robot: {start: [0.65, 3.3, 0.0]}
person:
  route:
    - [2.1, 3.3]
    - [6.2, 3.3]
    - [6.2, 5.7]
    - [1.2, 5.7]
    - [1.2, 7.9]
    - [9.9, 7.9]
    - [9.9, 5.7]
    - [10.9, 4.5]
    - [10.9, 3.3]
    - [7.2, 3.3]
    - [7.2, 1.0]
  speed: 0.5
  pauses: [{at: 2, seconds: 2.0}, {at: 6, seconds: 2.0}]
duration: 85
