# The gust scenario over 20 seeds (docs/faults.md "A gust beyond the design wind"):
# every run must finish the line; the rows carry the gust's figures (push_off_max_m,
# back_within_s, time_to_recover_s).
#   scarab campaign hil_sim/campaigns/gust.yaml --out runs/gust
groups:
  - name: gust
    scenario: gust
    seeds: 1-20
    time_limit_s: 600
