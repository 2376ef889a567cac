# The 2x3 raft with two spare bays: eight bays for six places.
name: raft-2x3-spares
description: >-
  The paper's 2x3 raft (places 1-6, as raft-2x3) with two spares, 7 and 8, at
  reserve places one spacing beyond the raft's right end. When bays are disabled
  the spares take the free places, 7 first, in the fill order below (the places
  nearest the spares first: a spare learns that a place is free from what it
  sees, or over the RF bus where it is allowed); a spare that takes a place
  leaves its reserve place empty. Sensing as raft-2x3.
spacing_m: 3.0
agents:
  - {id: 1, x: -1.0, y: 0.5}
  - {id: 2, x: 0.0, y: 0.5}
  - {id: 3, x: 1.0, y: 0.5}
  - {id: 4, x: -1.0, y: -0.5}
  - {id: 5, x: 0.0, y: -0.5}
  - {id: 6, x: 1.0, y: -0.5}
  - {id: 7, x: 2.0, y: 0.5}
  - {id: 8, x: 2.0, y: -0.5}
spares:
  bays: [7, 8]                     # in the order they take free places
  fill_order: [3, 6, 2, 5, 1, 4]   # free places are filled in this order
  plan_disabled: 2                 # gain sets for any two bays out
graph:
  type: visible
  range: 2.5
  occlusion_radius: 0.25
