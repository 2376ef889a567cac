# The triangle of triangle.yaml at 4 m instead of 3: a second shape with the same
# boats, for the `change_shape` swarm command.
name: triangle-wide
description: Three boats on an equilateral triangle, 4 m sides (change_shape test).
spacing_m: 4.0
agents:
  - {id: 1, x: 0.0, y: 0.57735}
  - {id: 2, x: -0.5, y: -0.288675}
  - {id: 3, x: 0.5, y: -0.288675}
graph:
  type: complete
