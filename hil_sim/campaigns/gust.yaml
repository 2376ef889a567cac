# The gust scenarios over 20 seeds each (docs/faults.md "A gust beyond the design wind"):
# every line run must finish, every raft form with no contact; the rows carry the
# gusts' figures (gust: push_off_max_m, back_within_s, time_to_recover_s; gust-raft:
# gust_min_separation_m, e_f_at_gust_end_m, e_f_back_after_gust_s).
#   scarab campaign hil_sim/campaigns/gust.yaml --out runs/gust
groups:
  - name: gust
    scenario: gust
    seeds: 1-20
    time_limit_s: 600
  - name: gust-raft
    scenario: gust-raft
    seeds: 1-20
    time_limit_s: 900
    e_t_limit_s: 180
