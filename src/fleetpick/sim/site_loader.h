// Builds the scenario's warehouse from its layout section: generated, a layout
// folder, or a ROS map with CSV tables; slotting is generated when the layout
// brings none. Geometry is validated here; reachability by SiteModel::build.
#pragma once

#include "fleetpick/sim/scenario.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick::sim {

Result<Warehouse> load_site_warehouse(const Scenario& scenario);

}  // namespace fleetpick::sim
