# The sandbar scenario's acceptance sweep (docs/formation.md "Obstacles"): every
# run must form and hold e_f < 0.1 m for 20 s with no hull touching another hull
# or an obstacle.
#   scarab campaign hil_sim/campaigns/sandbar.yaml --out runs/sandbar
groups:
  - name: sandbar
    scenario: sandbar
    seeds: 1-20
    time_limit_s: 1800
