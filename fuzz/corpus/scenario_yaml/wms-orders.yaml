# Orders from a WMS export (CSV: order_id, release_s, sku, quantity, function,
# priority, due_s) instead of a generated stream.
name: wms-orders
seed: 2
shift: 1h
layout:
  generate:
    aisles: 8
    bays_per_side: 30
orders:
  source: csv
  csv: orders/wms-export.csv
robots:
  count: 16
pickers:
  count: 6
policy:
  max_dwell: 45s
  rule: population_then_ratio
