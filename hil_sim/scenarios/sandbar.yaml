# Six bays form the 2x3 raft beside a sandbar that lies across several boats' straight
# paths (hil_sim/obstacles.py; docs/formation.md "Obstacles"). As raft-2x3 otherwise:
# random starts (--seed), 4 m/s gusty wind, 0.2 m/s current, sensor fidelity.
name: sandbar
description: Six bays form the 2x3 raft beside a sandbar that lies across the straight paths of the boats that start beyond it; no hull may touch it.
seed: 1
duration_s: 400          # upper bound; the run ends once the formation has held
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
  shape: raft-2x3            # onboard/formation/shapes/raft-2x3.yaml (3 m spacing)
  model: bay
  start_box_m: [40, 40]
  min_start_separation_m: 5.0
sensing:
  fidelity: sensor           # neighbour records straight from truth (hil_sim/sensing)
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
# A shoal 28 m long and 3 m wide across the start box, 3-6 m north of its centre:
# the boats that start north of it (one to all six, by seed) must go round it, and
# the raft forms beside it, mostly to the south, where wind and current carry the
# swarm (south-west). A marked rock lies in the south-west of the box.
obstacles:
  - kind: sandbar
    points_ned_m: [[3.0, -14.0], [6.0, -14.0], [6.0, 14.0], [3.0, 14.0]]
  - kind: hazard
    north_m: -9.0
    east_m: -15.0
    radius_m: 1.0
end:
  when: converged
  hold_s: 20.0               # e_f below the tolerance for 20 s ends the run
metrics:
  kind: formation
  tolerance_m: 0.1           # the paper used 1 m
  hull_radius_m: 0.6
