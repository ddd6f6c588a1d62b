# Pickers each work a zone of aisles (awareness c); robots skip to the region
# with the most active locations, and return right after the chosen item.
name: zoned-pickers
seed: 3
shift: 3h
layout:
  generate:
    aisles: 12
    bays_per_side: 24
    middle_cross_aisles: 1
orders:
  rate_per_hour: 700
  lines_per_order: {dist: poisson, mean: 2.2, min: 1}
  functions: {pick: 0.9, place: 0.07, maintenance: 0.03}
order_server:
  totes_per_robot: 6
robots:
  count: 30
pickers:
  count: 9
  awareness: zone
  zones: 3
  dispatch: longest_waiting
policy:
  max_dwell: 75s
  rule: active_locations
  resequence: return_after_chosen
