# `dock-gps` with the GPS lost mid-approach: the bay starts 114 m from the cube
# (beyond what its cameras see: the first cube fixes come at ~70 m), steers on
# GPS, loses the fix for 30 s from t = 10 s and gets it back. Its EKF coasts on
# the IMU with a growing covariance; past `lost_sigma_m` (2 m) the mission goes
# to `reacquire` (stops, bow towards the cube) until the fix is back, then
# approaches, finds the cube and holds the stand-off point for 60 s
# (docs/faults.md "A lost GPS"). Cameras, throttle map and GPS model as `dock-gps`.
name: dock-gps-loss
description: The dock-gps bay, 114 m out, loses GPS for 30 s mid-approach; its EKF coasts, it stops past its uncertainty bound, and docks when the fix returns.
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
    start: {north_m: -110.0, east_m: 30.0, heading_deg: 0.0}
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
faults:
  - {kind: gps_loss, boat: 1, start_s: 10.0, end_s: 40.0}
