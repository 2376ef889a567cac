# Boat-process end-to-end test: three boats, no GPS, compasses rotated by random
# angles, the world shifted, neighbours only through the simulated camera rig.
name: formation-triangle
description: >-
  Three bays from random starts in a 16 m box form a 3 m triangle from
  body-frame neighbour records alone (sensor fidelity), with the GPS off, each
  boat's heading reference rotated by a random angle and the world frame
  shifted. Light current and wind.
seed: 1
duration_s: 120
world_offset_ned_m: [250.0, -130.0]
fleet:
  shape: tests/data/triangle.yaml
  start_box_m: [16.0, 16.0]
  min_start_separation_m: 5.0
  gps: false
  compass_offsets: random
sensing:
  fidelity: sensor
environment:
  current_speed_mps: 0.1
  current_towards_deg: 30
  wind_speed_mps: 2.0
  wind_from_deg: 200
boat_config:
  mission:
    type: formation
metrics:
  kind: formation
  tolerance_m: 0.1
end:
  when: converged
  hold_s: 5.0
