# The paper's 2x3 "rafting" formation (SCARAB paper, Figure 1): two rows of three.
name: raft-2x3
description: >-
  Two rows of three boats, one spacing apart. Sensing: what a 360-degree camera
  rig (4 x 90 deg) sees within 2.5 spacings, a boat's hull hiding any boat behind
  it (the boat two places along a row is hidden by the one between).
spacing_m: 3.0
# Shape plane: seen from above, x right, y up (counter-clockwise), units of spacing_m.
agents:
  - {id: 1, x: -1.0, y: 0.5}
  - {id: 2, x: 0.0, y: 0.5}
  - {id: 3, x: 1.0, y: 0.5}
  - {id: 4, x: -1.0, y: -0.5}
  - {id: 5, x: 0.0, y: -0.5}
  - {id: 6, x: 1.0, y: -0.5}
graph:
  type: visible
  range: 2.5             # spacing units (7.5 m at 3 m spacing)
  occlusion_radius: 0.25 # spacing units: a hull within this of the line of sight hides the tag
