name: tiny
bounds: [0, 0, 10, 10]
shelves: [{min_x: 4, min_y: 5, max_x: 6, max_y: 8}]
stations: [{name: in, kind: induction, fiducial: 1}]
fiducials: [{id: 1, x: 1, y: 1, yaw: 0}, {id: 2, x: 3, y: 6}]
bins: [{bin: L01001A, fiducial: 2}]
