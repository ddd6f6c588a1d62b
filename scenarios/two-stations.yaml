# The small site with two induction and two packing stations, 5 m apart; each
# robot takes the least queued one (stations.rule, docs/model.md "Stations").
name: two-stations
seed: 7
shift: 4h
layout:
  generate:
    aisles: 6
    bays_per_side: 15
    induction_stations: 2
    packing_stations: 2
    station_spacing: 5m
orders:
  rate_per_hour: 260
robots:
  count: 12
pickers:
  count: 4
stations:
  rule: least_queued
policy:
  max_dwell: 60s
  rule: weighted
  resequence: rerank_all
