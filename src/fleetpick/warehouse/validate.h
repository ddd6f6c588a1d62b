// Geometry and consistency checks of a Warehouse, whatever its source.
//
// validate_geometry() reports, one problem per line (at most 20, then a count
// of the rest), each prefixed with `source` (the layout file or name):
//   - empty fiducial or bin table; no induction or no packing station;
//   - duplicate station names; a station, bin or slotted bin that refers to an
//     unknown fiducial or bin;
//   - an aisle numbered below 1 or twice, or whose corridor leaves the map
//     bounds, overlaps a shelf, wall or obstacle, or another aisle's corridor
//     (sharing an edge is no overlap);
//   - a fiducial outside the map bounds, inside a shelf, wall or obstacle
//     (edges count as inside), or on an occupied, unknown or missing pixel of
//     the SLAM raster.
// Reachability through free space is routing's validate_reachability().
// Pure; thread-safe.
#pragma once

#include <string_view>

#include "fleetpick/core/result.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

Status validate_geometry(const Warehouse& warehouse, std::string_view source);

}  // namespace fleetpick
