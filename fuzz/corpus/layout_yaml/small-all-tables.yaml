# A small hand-written layout: 2 aisles x 4 bays per side (docs/layout.md).
# Front (stations) at low y. Fiducials inline; bins and slotting as CSV tables.
name: small
bounds: [0, 0, 10, 17.6]
shelves:
  - [0, 9, 1, 14.6]     # single shelf, left wall
  - [4, 9, 6, 14.6]     # double shelf between aisles 1 and 2
  - [9, 9, 10, 14.6]    # single shelf, right wall
walls:
  - [0, 17.4, 4, 17.6]  # a stretch of back wall
obstacles:
  - [4.8, 7.2, 5.2, 7.6]  # a building column in the front cross aisle
aisles:
  - {number: 1, corridor: [1, 9, 4, 14.6]}
  - {number: 2, corridor: [6, 9, 9, 14.6]}
stations:
  - {name: induction-1, kind: induction, fiducial: 1}
  - {name: packing-1, kind: packing, fiducial: 2}
  - {name: charging-1, kind: charging, fiducial: 3}
tables:
  fiducials: fiducials.csv
  bins: bins.csv
  slotting: slotting.csv
