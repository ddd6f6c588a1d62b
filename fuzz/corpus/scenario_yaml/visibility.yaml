# Pickers only see robots within 12 m (the patent's picker "in the next
# aisle [who] may not initially know", ¶0055); after 2 min the supervisor
# directs someone anyway. S-shape sequencing; skip by population density.
name: visibility
seed: 11
shift: 3h
layout:
  generate:
    aisles: 10
    bays_per_side: 20
orders:
  rate_per_hour: 500
order_server:
  sequencing: s_shape
robots:
  count: 25
pickers:
  count: 7
  awareness: visibility
  visibility_radius: 12m
  visibility_fallback: 2min
  pick_time_per_line: {dist: triangular, lo: 3s, mode: 5s, hi: 12s}
  pick_time_per_unit: {dist: exponential, mean: 2s}
policy:
  max_dwell: 60s
  rule: density
