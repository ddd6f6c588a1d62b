# An M/M/c queue as a fleetpick scenario (bench/mmc_heapq.py simulates the
# same model in plain Python; docs/benchmarks.md compares the two).
#   customers: orders, Poisson at 540/h, each 1 line x 1 unit;
#   servers:   c = 10 pickers, exponential service with mean 60 s
#              (rho = 540 / 3600 * 60 / 10 = 0.9);
#   travel:    negligible for the queue. One SKU, so every robot visits the
#              same stop and a picker never walks (0 m from robot to robot);
#              a robot's drive from induction to the stop is the same for
#              every robot, so arrivals at the stop are the Poisson release
#              times shifted by a constant, and still Poisson. 300 robots and
#              a lane each at the stations: an order never waits for a robot.
#   discipline: no skipping (policy.skipping: false), so the wait ends only
#              when a picker starts the pick. The mean wait of M/M/c does not
#              depend on which waiting robot a free picker takes.
# The wait in queue is a visit's dwell (visits.csv: dwell_end - arrival).
name: mmc
seed: 1
shift: 168h
layout:
  generate:
    aisles: 2
    bays_per_side: 4
  slotting:
    sku_count: 1
orders:
  rate_per_hour: 540
  profile: []
  lines_per_order: {dist: fixed, value: 1}
  units_per_line: {dist: fixed, value: 1}
order_server:
  totes_per_robot: 1
induction:
  lanes: 300
  time: 1s
packing:
  lanes: 300
  time: 1s
robots:
  count: 300
  dock_time: 0s       # negligible travel: no per-stop docking either
  departure_time: 0s
pickers:
  count: 10
  pick_time_per_line: {dist: exponential, mean: 60s}
  pick_time_per_unit: 0s
policy:
  skipping: false
output:
  time_series_interval: 1h
