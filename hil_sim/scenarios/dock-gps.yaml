# The dock with GPS on: the same bay, start, cube, stand-off point and 0.2 m/s
# current as `dock`, but the autopilot has a GNSS fix (the emulator's default
# receiver: 5 Hz, 0.3 m white noise per axis, hil_sim/autopilot/sitl-bay.parm).
# The boat's EKF fuses GPS with the cube fixes; beside it the boat runs the same
# EKF on IMU + GPS alone, and metrics.json compares the two
# (position_rmse_m against gps_only_position_rmse_m, docs/docking.md).
#
# Camera rig: a long-range forward camera (60 deg, 10 Hz, for the search from
# 40 m) and four 90 deg cameras all round (5 Hz): holding station against a
# current that runs across the line to the cube puts the cube abeam, out of a
# lone forward camera's view (docs/docking.md "Why one forward camera cannot
# hold"). The throttle map is the bay's, measured in calm water
# (docs/docking.md "Throttle map").
name: dock-gps
description: One bay with GPS on finds the docking cube from 40 m, goes to a stand-off point in the cube's frame and holds it for 60 s in 0.2 m/s current; fused GPS + cube against GPS alone.
seed: 1
duration_s: 400            # upper bound; the run ends after the 60 s hold
physics_rate_hz: 50
control_period_s: 0.1
environment:
  current_speed_mps: 0.2
  current_towards_deg: 100
  wind_speed_mps: 2.0
  wind_from_deg: 300
  gust_std_mps: 0.4
  gust_time_constant_s: 4.0
  wave_hs_m: 0.05
  wave_tp_s: 2.0
  wave_from_deg: 300
cube:                      # the docking cube: its known world pose (tag 0's face looks south)
  north_m: 0.0
  east_m: 0.0
  heading_deg: 180.0
boats:
  - id: 1
    model: bay
    gps: true
    start: {north_m: -38.0, east_m: 12.0, heading_deg: 60.0}   # 40 m out, cube off to port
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
      # the bay's calm-water throttle -> speed, from steady runs of hil_sim/boats/bay.yaml
      feedforward: [[0.0, 0.0], [0.1, 0.095], [0.2, 0.145], [0.5, 0.27], [1.0, 0.455], [1.5, 0.64], [2.0, 0.82]]
  mission:
    type: dock
    standoff_cube_m: [5.0, 0.0]   # 5 m out in front of tag 0's face
    hold_s: 60.0
  # The EKF told the receiver it has: the emulator's GPS (SIM_GPS_NOISE, EMU_GPS_DRIFT in
  # firmware_params/sitl-bay.parm) is 0.3 m white noise with no slow drift, where
  # the EKF's default GPS model is an M8-class receiver (1.3 m slow + 0.7 m white).
  # A crew sets these to their receiver's figures the same way.
  estimation:
    ekf:
      gps:
        position_sigma_m: 0.3
        bias_sigma_m: 0.05
end:
  when: station_held
  radius_m: 1.0
  hold_s: 60.0
metrics:
  kind: dock
