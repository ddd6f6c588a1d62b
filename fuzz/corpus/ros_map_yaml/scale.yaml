image: map.png
resolution: 0.05
origin: [-1.5, 2.25, 0.0]
negate: 1
mode: scale
occupied_thresh: 0.6
free_thresh: 0.4
