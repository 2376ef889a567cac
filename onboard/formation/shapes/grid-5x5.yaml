# A 5x5 grid.
name: grid-5x5
description: >-
  Twenty-five boats on a 5x5 grid one spacing apart. Sensing: a 360-degree rig
  within 2.3 spacings (row, column, diagonal and knight's-move neighbours, up to
  16 per boat; farther boats are hidden or out of range), so each boat uses only
  its local patch of the grid.
spacing_m: 3.0
agents:
  - {id: 1, x: -2.0, y: 2.0}
  - {id: 2, x: -1.0, y: 2.0}
  - {id: 3, x: 0.0, y: 2.0}
  - {id: 4, x: 1.0, y: 2.0}
  - {id: 5, x: 2.0, y: 2.0}
  - {id: 6, x: -2.0, y: 1.0}
  - {id: 7, x: -1.0, y: 1.0}
  - {id: 8, x: 0.0, y: 1.0}
  - {id: 9, x: 1.0, y: 1.0}
  - {id: 10, x: 2.0, y: 1.0}
  - {id: 11, x: -2.0, y: 0.0}
  - {id: 12, x: -1.0, y: 0.0}
  - {id: 13, x: 0.0, y: 0.0}
  - {id: 14, x: 1.0, y: 0.0}
  - {id: 15, x: 2.0, y: 0.0}
  - {id: 16, x: -2.0, y: -1.0}
  - {id: 17, x: -1.0, y: -1.0}
  - {id: 18, x: 0.0, y: -1.0}
  - {id: 19, x: 1.0, y: -1.0}
  - {id: 20, x: 2.0, y: -1.0}
  - {id: 21, x: -2.0, y: -2.0}
  - {id: 22, x: -1.0, y: -2.0}
  - {id: 23, x: 0.0, y: -2.0}
  - {id: 24, x: 1.0, y: -2.0}
  - {id: 25, x: 2.0, y: -2.0}
graph:
  type: visible
  range: 2.3
  occlusion_radius: 0.25
# From random starts 25 boats are tangled; forming loose first (1.5 x the spacing,
# then shrinking) gives them room to pass. How long: bays from the scenario's start
# box need about 200 s to gather loosely (docs/formation.md, "Loose start").
loose_start: {scale: 1.5, hold_s: 200, ramp_s: 80}
