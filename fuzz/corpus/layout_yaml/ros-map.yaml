name: mapped
ros_map: map.yaml
tables: {fiducials: fiducials.csv, bins: bins.csv, stations: stations.csv}
