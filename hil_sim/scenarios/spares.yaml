# Eight bays for the six places of the 2x3 raft (raft-2x3's world): the raft forms with
# the two spares at their reserve places beside it (shape raft-2x3-spares); bay 3 (a
# corner beside spare 7) is disabled at 120 s and bay 6 (the corner beside spare 8) at
# 150 s, after the raft has formed on most seeds (a bay that stops while the raft still
# gathers is another test: docs/formation.md "Spares"). Each boat tells on its own that they no longer move under their own power, the
# spares 7 and 8 take places 3 and 6, and the disabled hulls drift clear with wind and current while the
# live boats keep off them. e_f is measured on the six places, filled by the bays in
# them. With --rf the boats also tell each other over the bus.
name: spares
description: Eight bays for the 2x3 raft; two are disabled mid-run, the spares take their places and the disabled hulls drift clear.
seed: 1
duration_s: 460
physics_rate_hz: 50
control_period_s: 0.1
environment:
  current_speed_mps: 0.2
  current_towards_deg: 250
  wind_speed_mps: 4.0
  wind_from_deg: 30
  gust_std_mps: 0.8
  gust_time_constant_s: 4.0
  wave_hs_m: 0.1
  wave_tp_s: 2.0
  wave_from_deg: 40
fleet:
  shape: raft-2x3-spares     # onboard/formation/shapes/raft-2x3-spares.yaml
  model: bay
  start_box_m: [40, 40]
  min_start_separation_m: 5.0
sensing:
  fidelity: sensor
faults:
  - {kind: disable, boat: 3, start_s: 120.0}
  - {kind: disable, boat: 6, start_s: 150.0}
boat_config:
  output_mode: steer_throttle
  # The formation tick runs at 10 Hz on ATTITUDE alone (no GPS): streams at 10 Hz
  # give it every sample it uses, and halve the telemetry each boat parses.
  autopilot:
    stream_rate_hz: 10
  # The bay's calibration (python -m tools.calibrate_bay; checked by
  # tests/onboard/formation/test_bay_calibration.py): without GPS the formation mission's
  # speed is open loop, so the feed-forward map IS the speed. Steady straight runs
  # at fixed throttles, ahead and astern, in calm water give the map; reverse points
  # and throttle_min -1 let the mission brake and back. A coast-down gives the surge
  # drag per unit mass of the mission's surge model (docs/formation.md).
  control:
    speed:
      throttle_min: -1.0
      feedforward: [[-2.144, -1.0], [-1.662, -0.8], [-1.183, -0.6], [-0.711, -0.4], [-0.482, -0.3],
                    [-0.266, -0.2], [-0.168, -0.15], [-0.084, -0.1], [-0.023, -0.05], [0.0, 0.0],
                    [0.03, 0.05], [0.107, 0.1], [0.21, 0.15], [0.328, 0.2], [0.582, 0.3],
                    [0.848, 0.4], [1.393, 0.6], [1.945, 0.8], [2.5, 1.0]]
  mission:
    type: formation
    formation:
      control:
        surge_drag_linear_per_s: 0.1818     # c1 = X_u / (m - X_udot) = 4 / 22
        surge_drag_quadratic_per_m: 0.2909  # c2 = X_uu / (m - X_udot) = 6.4 / 22
        thrust_lag_s: 0.235                 # a start from rest (thrust ~ n^2, n with 0.15 s)
end:
  when: converged
  hold_s: 20.0               # e_f below the tolerance for 20 s ends the run
metrics:
  kind: formation
  tolerance_m: 0.1           # the paper used 1 m
  hull_radius_m: 0.6
