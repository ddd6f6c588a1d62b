orders:
  rate_per_hour: 1e12
