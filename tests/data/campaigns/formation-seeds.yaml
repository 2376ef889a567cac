# The slow suite's seed sweep (tests/hil_sim/test_swarm_seeds.py): every
# formation scenario over a few seeds, each run to e_f < 0.1 m held for 20 s
# with no contact. grid-5x5's 11 and 16: a few boats are cut off early in the
# gathering and must search.
groups:
  - name: raft-2x3
    scenario: raft-2x3
    seeds: 1-20
    time_limit_s: 900
    e_t_limit_s: 120
  - name: x-5
    scenario: x-5
    seeds: 1-20
    time_limit_s: 900
    e_t_limit_s: 120
  - name: grid-3x3
    scenario: grid-3x3
    seeds: 1-3
    time_limit_s: 1200
    e_t_limit_s: 240
  - name: grid-5x5
    scenario: grid-5x5
    seeds: [1, 2, 3, 11, 16]
    time_limit_s: 3600
    e_t_limit_s: 600
