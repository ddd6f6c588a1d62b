# The AWS RoboMaker small warehouse: a real SLAM map (ROS map_server output,
# data/maps/aws-robomaker-small-warehouse-002, MIT-0, see its SOURCE.md) with
# hand-placed fiducials, bins and stations.
name: aws-small-warehouse
seed: 4
shift: 2h
layout:
  source: ros_map
  path: ../data/maps/aws-robomaker-small-warehouse-002/map.yaml
  fiducials: maps/aws-small-warehouse/fiducials.csv
  bins: maps/aws-small-warehouse/bins.csv
  stations: maps/aws-small-warehouse/stations.csv
  slotting_csv: maps/aws-small-warehouse/slotting.csv
  routing_resolution: 0.25
orders:
  rate_per_hour: 90
robots:
  count: 6
pickers:
  count: 2
policy:
  max_dwell: 60s
