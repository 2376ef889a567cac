# A short dock for the end-to-end test (tests/onboard/test_boat_dock_e2e.py): the
# bay starts 16 m from the cube with GPS off, in the dock scenario's current,
# with the camera rig and throttle map proposed for `dock` (docs/docking.md).
name: dock-short
description: One bay, GPS off, 16 m from the docking cube; reaches the stand-off point and holds it for 10 s.
seed: 3
duration_s: 70
environment:
  current_speed_mps: 0.2
  current_towards_deg: 100
  wind_speed_mps: 2.0
  wind_from_deg: 300
cube: {north_m: 0.0, east_m: 0.0, heading_deg: 180.0}
boats:
  - id: 1
    model: bay
    gps: false
    start: {north_m: -15.0, east_m: 6.0, heading_deg: 120.0}   # the cube behind the boat, to port
sensing:
  fidelity: camera
  frame_latency_s: 0.1
  cameras:
    - {name: front, yaw_deg: 0, hfov_deg: 60, rate_hz: 10}
    - {name: fwd90, yaw_deg: 0, hfov_deg: 90, rate_hz: 5}
    - {name: starboard, yaw_deg: 90, hfov_deg: 90, rate_hz: 5}
    - {name: aft, yaw_deg: 180, hfov_deg: 90, rate_hz: 5}
    - {name: port, yaw_deg: -90, hfov_deg: 90, rate_hz: 5}
boat_config:
  output_mode: steer_throttle
  control:
    speed:
      feedforward: [[0.0, 0.0], [0.1, 0.095], [0.2, 0.145], [0.5, 0.27], [1.0, 0.455], [1.5, 0.64], [2.0, 0.82]]
  mission:
    type: dock
    standoff_cube_m: [5.0, 0.0]
    hold_s: 10.0
end:
  when: station_held
  radius_m: 1.0
  hold_s: 10.0
metrics:
  kind: dock
