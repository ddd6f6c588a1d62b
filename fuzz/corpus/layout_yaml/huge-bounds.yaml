name: big
bounds: [0, 0, 1e6, 1e6]
fiducials: [{id: 1, x: 1, y: 1}]
