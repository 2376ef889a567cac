# The 2x3 raft forming (raft-2x3's world and fleet) in a squall: 8 m/s more wind on
# every boat from 20 s to 40 s (12 m/s over the scenario's gusty 4 m/s), while they are
# still gathering. The whole fleet is set downwind; what matters is how close the
# hulls come while it blows and whether the raft then forms
# (docs/faults.md "A gust beyond the design wind").
name: gust-raft
description: The 2x3 raft forms while an 8 m/s gust beyond the design wind blows on every boat for 20 s.
seed: 1
duration_s: 400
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
  shape: raft-2x3
  model: bay
  start_box_m: [40, 40]
  min_start_separation_m: 5.0
sensing:
  fidelity: sensor
faults:
  - {kind: gust, boat: 1, start_s: 20.0, end_s: 40.0, speed_mps: 8.0}
  - {kind: gust, boat: 2, start_s: 20.0, end_s: 40.0, speed_mps: 8.0}
  - {kind: gust, boat: 3, start_s: 20.0, end_s: 40.0, speed_mps: 8.0}
  - {kind: gust, boat: 4, start_s: 20.0, end_s: 40.0, speed_mps: 8.0}
  - {kind: gust, boat: 5, start_s: 20.0, end_s: 40.0, speed_mps: 8.0}
  - {kind: gust, boat: 6, start_s: 20.0, end_s: 40.0, speed_mps: 8.0}
boat_config:
  output_mode: steer_throttle
  autopilot:
    stream_rate_hz: 10
  # raft-2x3's calibrated bay (see that file)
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
        surge_drag_linear_per_s: 0.1818
        surge_drag_quadratic_per_m: 0.2909
        thrust_lag_s: 0.235
end:
  when: converged
  hold_s: 20.0
metrics:
  kind: formation
  tolerance_m: 0.1
  hull_radius_m: 0.6
