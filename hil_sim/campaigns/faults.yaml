# The fault scenarios over 20 seeds each (docs/faults.md): every formation run must form the
# raft with no contact, every line run finish; the rows carry each scenario's own figures
# (link-loss: thrust_zero_after_loss_s, thrust_stopped_in_time, resumed).
#   scarab campaign hil_sim/campaigns/faults.yaml --out runs/faults
groups:
  - name: link-loss
    scenario: link-loss
    seeds: 1-20
    time_limit_s: 900
    e_t_limit_s: 180
  - name: thruster-fail
    scenario: thruster-fail
    seeds: 1-20
    time_limit_s: 900
  - name: gps-loss
    scenario: gps-loss
    seeds: 1-20
    time_limit_s: 900
  - name: camera-blackout
    scenario: camera-blackout
    seeds: 1-20
    time_limit_s: 900
    e_t_limit_s: 180
  - name: fog
    scenario: fog
    seeds: 1-20
    time_limit_s: 900
    e_t_limit_s: 240
