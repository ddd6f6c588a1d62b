// Layout folders: a layout.yaml plus CSV tables (format in docs/layout.md).
//
//   name: small-site
//   bounds: [0, 0, 30, 20]                 # [min_x, min_y, max_x, max_y] in metres
//   shelves: [[0, 5, 1, 15], {min_x: 4, min_y: 5, max_x: 6, max_y: 15}]
//   walls: []
//   obstacles: []
//   aisles: [{number: 1, corridor: [1, 5, 4, 15]}]
//   stations: [{name: induction-1, kind: induction, fiducial: 1}]
//   ros_map: map.yaml                      # optional raster base map
//   tables: {fiducials: fiducials.csv, bins: bins.csv, slotting: slotting.csv,
//            stations: stations.csv}       # paths relative to the YAML's folder
//   # instead of tables.fiducials / tables.bins, inline lists:
//   fiducials: [{id: 1, x: 2.5, y: 3, yaw: 1.5708}]
//   bins: [{bin: L01001A, fiducial: 1}]
//
// Loading checks structure (types, unknown keys, duplicate ids/bins/station
// names, references to unknown fiducials or bins) and reports
// "file:line[:col]: key: what is wrong". Geometry (fiducials in free space) and
// reachability are checked separately (validate.h, routing.h).
// Numbers are written in their shortest exact form: save then load gives an
// equal Warehouse (operator==).
#pragma once

#include <optional>
#include <string>

#include "fleetpick/core/result.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

// `path` is a folder holding layout.yaml, or the YAML file itself.
Result<Warehouse> load_layout(const std::string& path);

// Parses layout YAML text. Relative table paths resolve against base_dir.
// `source` names the file in error messages.
Result<Warehouse> parse_layout_yaml(std::string_view text, const std::string& source,
                                    const std::string& base_dir);

// The layout.yaml text for a warehouse whose tables are stored next to it
// (fiducials.csv, bins.csv, slotting.csv; map.yaml if it has a raster).
std::string layout_to_yaml(const Warehouse& warehouse);

// Writes layout.yaml, fiducials.csv, bins.csv, slotting.csv (and map.yaml +
// map.pgm for a raster) into dir, which is created if missing.
Status save_layout(const Warehouse& warehouse, const std::string& dir);

// Where two models differ first ("fiducials[12]: pose differs ..."), or
// nullopt if they are equal. For tests and diagnostics.
std::optional<std::string> describe_difference(const Warehouse& a, const Warehouse& b);

}  // namespace fleetpick
