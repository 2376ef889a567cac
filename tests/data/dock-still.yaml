# The file-camera test (tests/onboard/perception/test_boat_camera_files.py): calm
# water, the bay's autopilot left disarmed, so nothing moves and every run shows
# its cameras the same scene: the docking cube 12 m ahead and boat 2 beside it.
name: dock-still
description: Calm water, two bays at rest; boat 1 sees the docking cube and boat 2 (camera fidelity).
seed: 5
duration_s: 60
environment:
  current_speed_mps: 0.0
  wind_speed_mps: 0.0
  wave_hs_m: 0.0
cube: {north_m: 0.0, east_m: 0.0, heading_deg: 180.0}
boats:
  - id: 1
    model: bay
    gps: false
    start: {north_m: -12.0, east_m: 0.5, heading_deg: 5.0}
    params_file: dock-still-disarmed.parm
  - id: 2
    model: bay
    gps: false
    start: {north_m: -6.0, east_m: -2.5, heading_deg: 70.0}
sensing:
  fidelity: camera
  frame_latency_s: 0.1
  cameras:
    - {name: front, yaw_deg: 0, hfov_deg: 60, rate_hz: 10}
    - {name: port, yaw_deg: -60, hfov_deg: 90, rate_hz: 5}
boat_config:
  mission:
    type: dock
    standoff_cube_m: [5.0, 0.0]
