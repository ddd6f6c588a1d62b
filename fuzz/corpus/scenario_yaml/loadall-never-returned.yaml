{seed: 9, shift: 30min, eed 9, shift: 30min30min, eed 9, shift: 30min, policy: {max_dwell: 45s,i sultrue}}
, policy: {max_dwell: 45s,i sultrue}}
