# The short dock of tests/data/dock-short.yaml with the autopilot set up for
# ExternalNav (firmware_params/bay-field.extnav.parm over the emulator's defaults) and
# the boat sending its own pose (autopilot.external_nav): the emulated autopilot's
# position comes from the boat's cube fixes (tests/onboard/link/test_boat_external_nav.py).
name: dock-short-extnav
description: dock-short with the boat's pose fed to the autopilot's EKF3 as ExternalNav.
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
    params_file: ../../firmware_params/bay-field.extnav.parm
    start: {north_m: -15.0, east_m: 6.0, heading_deg: 120.0}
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
  autopilot:
    external_nav: true
    ekf_origin_deg: [32.7060, -97.1895]     # the scenario's home point (local NED origin)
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
