{image: m.pgm, resolution: 0.1, origin: [1, 2, 1e-10], negate: true}
