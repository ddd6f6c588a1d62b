# A small site for quick experiments: 6 aisles, 12 robots, 4 pickers.
name: small-site
seed: 7
shift: 4h
layout:
  generate:
    aisles: 6
    bays_per_side: 15
orders:
  rate_per_hour: 260
robots:
  count: 12
pickers:
  count: 4
policy:
  max_dwell: 60s
  rule: weighted
  resequence: rerank_all
