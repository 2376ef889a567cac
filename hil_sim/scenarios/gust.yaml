# The line scenario's bay (200 m, a gusty 5 m/s easterly and 0.3 m/s current across
# its track) in a squall: 10 m/s more from the east from 40 s to 60 s, 57 m along the
# line, twice the most the scenario's own wind gives (13.9-16.7 m/s in all). Its
# heading loop saturates, it is set off the line while the gust blows and takes the
# line up again after it (docs/faults.md "A gust beyond the design wind").
name: gust
description: The line bay under a 10 m/s gust beyond the design wind for 20 s; it is pushed off the line, takes it up again and finishes.
seed: 1
duration_s: 300            # upper bound; the run ends when the boat reaches the far end
physics_rate_hz: 50
control_period_s: 0.1
home: {lat_deg: 32.7060, lon_deg: -97.1895, alt_m: 168.0}   # Lake Arlington, TX
environment:                 # keys: docs/physics.md, "Environment"
  current_speed_mps: 0.3
  current_towards_deg: 270     # flows west, across the northbound track
  wind_speed_mps: 5.0
  wind_from_deg: 90            # blows from the east, across the track
  gust_std_mps: 1.0
  gust_time_constant_s: 4.0
  wave_hs_m: 0.25
  wave_tp_s: 2.5
  wave_from_deg: 120
boats:
  - id: 1
    model: bay
    start: {north_m: 0.0, east_m: 0.0, heading_deg: 0.0}
boat_config:
  output_mode: steer_throttle
  mission:
    type: waypoints
    waypoints_ned_m: [[0, 0], [200, 0]]
    speed_mps: 1.5
faults:
  - {kind: gust, boat: 1, start_s: 40.0, end_s: 60.0, speed_mps: 10.0}
end:
  when: mission_complete
  radius_m: 3.0
metrics:
  kind: line
  settle_along_track_m: 20   # cross-track is scored after the first 20 m of the line
  back_within_m: 1.0         # "back on the line": the scenario's own wind keeps it within 0.9 m
