robots:
  speed: 1e-300
