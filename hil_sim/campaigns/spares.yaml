# The spares scenario's acceptance sweep (docs/formation.md "Spares"): eight bays for the
# 2x3 raft, bays 3 and 6 disabled at 120 s and 150 s; every run must complete the raft
# with the spares and hold e_f < 0.1 m on the six places for 20 s with no hull touching
# another (the disabled ones included), once with each boat on its own and once with
# the 'disabled' notices on the loopback RF bus. Rows carry declare_s_max (a bay's
# stop until the first boat declared it, the worse of the two), swap_s_max (until
# every live boat held it out), refilled_s and false_alarm_count; the summary's
# "Spares" table gathers them per group.
#   scarab campaign hil_sim/campaigns/spares.yaml --out runs/spares
groups:
  - name: spares
    scenario: spares
    seeds: 1-20
    time_limit_s: 1800
  - name: spares-rf
    scenario: spares
    seeds: 1-20
    time_limit_s: 1800
    overrides: {rf_bus: true}
