# A healthy boat for `scarab preflight` (tests/onboard/test_boat_preflight.py): one bay
# with GPS, 8 m south of the docking cube and facing it, one small camera at 5 Hz.
name: preflight-dock
description: One bay with GPS facing the docking cube from 8 m; one 320x240 camera at 5 Hz.
seed: 1
duration_s: 600
cube: {north_m: 0.0, east_m: 0.0, heading_deg: 180.0}
boats:
  - id: 1
    model: bay
    gps: true
    start: {north_m: -8.0, east_m: 0.0, heading_deg: 0.0}
sensing:
  fidelity: camera
  frame_latency_s: 0.05
  cameras:
    - {name: front, yaw_deg: 0, hfov_deg: 60, width_px: 320, height_px: 240, rate_hz: 5}
boat_config:
  output_mode: steer_throttle
  mission:
    type: dock
    standoff_cube_m: [5.0, 0.0]
end:
  when: station_held
  radius_m: 1.0
  hold_s: 60.0
metrics:
  kind: dock
