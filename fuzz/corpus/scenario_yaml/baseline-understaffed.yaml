# Today's practice on an understaffed shift: robots never skip.
name: baseline-understaffed
seed: 5
shift: 2h
layout:
  generate:
    aisles: 8
    bays_per_side: 20
orders:
  rate_per_hour: 600
robots:
  count: 30
pickers:
  count: 5
policy:
  skipping: false
