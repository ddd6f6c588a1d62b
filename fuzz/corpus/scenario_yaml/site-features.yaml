# Seed: the keys added with issue 11 (traffic, charging, several stations,
# dock times) and the warm-up, together.
name: site-features
seed: 3
shift: 2h
warm_up: 15m
layout:
  generate:
    aisles: 4
    bays_per_side: 8
    induction_stations: 2
    packing_stations: 2
    chargers: 2
stations:
  rule: nearest
traffic:
  model: zones
  lane_width: 1.5m
  robot_spacing: 1.5m
charging:
  enabled: true
  drain_per_km: 0.5
  drain_per_hour: 8
  threshold: 30
  critical: 10
  rate_per_hour: 60
  leave_at: 90
  initial: 40
  initial_spread: 20
robots:
  count: 6
  dock_time: 3s
  departure_time: 1s
pickers:
  count: 2
  patrol: on
