# A small shape for the boat-process end-to-end test: three boats on an
# equilateral triangle, one spacing per side, everyone sensing everyone.
name: triangle
description: Three boats on an equilateral triangle (boat-process e2e test).
spacing_m: 3.0
agents:
  - {id: 1, x: 0.0, y: 0.57735}
  - {id: 2, x: -0.5, y: -0.288675}
  - {id: 3, x: 0.5, y: -0.288675}
graph:
  type: complete
