{seed: 9, shift: 30min, policy: {max_dwell: 45s, rule: density, skipping: true}}
