orders:
  lines_per_order: {dist: geometric, mean: 1e300, min: 1}
  units_per_line: {dist: uniform, lo: 1, hi: 9223372036854775807}
