orders:
  rate_per_hour: 500
  profile: [{from: 0h, factor: 0.5}, {from: 1h, factor: 2}]
