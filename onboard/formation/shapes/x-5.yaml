# The paper's X (SCARAB paper, Figure 9): a centre boat and four on the diagonals.
name: x-5
description: >-
  Five boats in an X: the centre and the four corners of a square two spacings
  across (the corners and centre of a 3x3 grid). Sensing: a 360-degree rig within
  2.5 spacings; the centre hides each corner from the opposite corner.
spacing_m: 3.0
agents:
  - {id: 1, x: -1.0, y: 1.0}
  - {id: 2, x: 1.0, y: 1.0}
  - {id: 3, x: 0.0, y: 0.0}
  - {id: 4, x: -1.0, y: -1.0}
  - {id: 5, x: 1.0, y: -1.0}
# No edge joins opposite corners (the centre hides them): a fold that puts them side
# by side meets every edge, so they push off each other (docs/formation.md, "The
# non-neighbour push, swept").
push_off_folds: true
graph:
  type: visible
  range: 2.5
  occlusion_radius: 0.25
