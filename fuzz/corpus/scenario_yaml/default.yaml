# The embedded default scenario, spelled out: the default 20-aisle site,
# 60 robots, 20 pickers, an 8-hour shift at 1500 orders/h on average.
# `fleetpick simulate --print-scenario` shows every key with its value.
name: default
seed: 1
shift: 8h
