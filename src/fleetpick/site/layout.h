// The layout section of a scenario and the warehouse it describes: generated,
// a layout folder, or a ROS map with CSV tables; slotting is generated when
// the layout brings none. Geometry is validated here; reachability by
// SiteModel::build (site_model.h).
//
// Everything a site needs and nothing about demand, fleet or policy, so that
// the simulator and the live server build the same site from the same keys
// (`layout.*`, docs/scenario.md).
#pragma once

#include <string>

#include "fleetpick/core/result.h"
#include "fleetpick/warehouse/generator.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

enum class LayoutSource { kGenerate, kFolder, kRosMap };

struct LayoutSection {
  LayoutSource source = LayoutSource::kGenerate;
  LayoutParams generate;                  // for kGenerate
  std::string path;                       // layout folder/yaml, or ROS map yaml
  std::string fiducials, bins, stations;  // CSV tables for kRosMap
  std::string slotting_csv;               // optional for kRosMap
  SlottingParams slotting;                // generated unless the layout has slotting
  double routing_resolution_m = 0.5;
};

// The warehouse of `layout`, with generated slotting if it has none. Errors
// name the file and what was wrong with it.
Result<Warehouse> load_site_warehouse(const LayoutSection& layout);

}  // namespace fleetpick
