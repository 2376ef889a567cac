# The default suite's campaign: two groups, two seeds each, five seconds of sim
# time per run (tests/hil_sim/campaign).
groups:
  - name: triangle
    scenario: ../formation-triangle.yaml
    seeds: 1-2
    overrides: {duration_s: 5}
  - name: line
    scenario: line
    seeds: [1, 2]
    overrides: {duration_s: 5, environment: {wind_speed_mps: 6.0}}
