image: "a b.pgm"
resolution: 1e-9
origin: [0, 0, 0]
mode: raw
