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
fiducials:
  - {id: 1, x: 3, y: 3, yaw: -1.5707963}
  - {id: 2, x: 7, y: 3, yaw: -1.5707963}
  - {id: 3, x: 9, y: 1.5, yaw: -1.5707963}
  - {id: 1001, x: 1.5, y: 9.7, yaw: 3.14159265}
  - {id: 1002, x: 1.5, y: 11.1, yaw: 3.14159265}
  - {id: 1003, x: 1.5, y: 12.5, yaw: 3.14159265}
  - {id: 1004, x: 1.5, y: 13.9, yaw: 3.14159265}
  - {id: 1005, x: 3.5, y: 9.7, yaw: 0}
  - {id: 1006, x: 3.5, y: 11.1, yaw: 0}
  - {id: 1007, x: 3.5, y: 12.5, yaw: 0}
  - {id: 1008, x: 3.5, y: 13.9, yaw: 0}
  - {id: 2001, x: 6.5, y: 9.7, yaw: 3.14159265}
  - {id: 2002, x: 6.5, y: 11.1, yaw: 3.14159265}
  - {id: 2003, x: 6.5, y: 12.5, yaw: 3.14159265}
  - {id: 2004, x: 6.5, y: 13.9, yaw: 3.14159265}
  - {id: 2005, x: 8.5, y: 9.7, yaw: 0}
  - {id: 2006, x: 8.5, y: 11.1, yaw: 0}
  - {id: 2007, x: 8.5, y: 12.5, yaw: 0}
  - {id: 2008, x: 8.5, y: 13.9, yaw: 0}
tables:
  bins: bins.csv
  slotting: slotting.csv
