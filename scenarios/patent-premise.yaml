# The patent's premise (¶0054-0055): pickers know only of the robots they can
# see, about 12 m around them (the picker "in the next aisle [who] may not
# initially know" a robot waits); after 2 min a supervisor directs someone.
# Robots are not the bottleneck (many robots per picker), and the order
# server always has work (saturation), so units/h measures the maximum
# sustainable rate: the question is whether leaving a face pays.
name: patent-premise
seed: 7
shift: 4h
layout:
  generate:
    aisles: 12
    bays_per_side: 30
orders:
  saturation: true
robots:
  count: 60
pickers:
  count: 10
  awareness: visibility
  visibility_radius: 12m
  visibility_fallback: 2min
policy:
  max_dwell: 60s
