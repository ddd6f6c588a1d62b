# The large-site benchmark: 1000 robots and 300 pickers for an 8-hour shift
# on a 99-aisle site (bin codes hold two aisle digits, so 99 is the largest
# generated site; see docs/layout.md), 40 bays per side: 7920 pick faces.
name: large
seed: 1
shift: 8h
layout:
  generate:
    aisles: 99
    bays_per_side: 40
    induction_stations: 1
    packing_stations: 1
orders:
  rate_per_hour: 22000
induction:
  lanes: 40
packing:
  lanes: 40
robots:
  count: 1000
pickers:
  count: 300
