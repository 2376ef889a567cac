# The formation sweeps of docs/formation.md ("Never touch, never stall"): every
# run must form and hold e_f < 0.1 m for 20 s with no contact, within the
# group's e_t limit.
#   scarab campaign hil_sim/campaigns/formation-sweeps.yaml --out runs/sweeps
groups:
  - name: raft-2x3
    scenario: raft-2x3
    seeds: 1-200
    time_limit_s: 900
    e_t_limit_s: 120
  - name: x-5
    scenario: x-5
    seeds: 1-200
    time_limit_s: 900
    e_t_limit_s: 120
  - name: grid-3x3
    scenario: grid-3x3
    seeds: 1-50
    time_limit_s: 1200
    e_t_limit_s: 240
  - name: grid-5x5
    scenario: grid-5x5
    seeds: 1-30
    time_limit_s: 3600
    e_t_limit_s: 600
  - name: raft-2x3-camera
    scenario: raft-2x3
    fidelity: camera
    seeds: 1-20
    time_limit_s: 3600
    e_t_limit_s: 120
