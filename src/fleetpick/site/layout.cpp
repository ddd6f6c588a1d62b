#include "fleetpick/site/layout.h"

#include "fleetpick/warehouse/generator.h"
#include "fleetpick/warehouse/layout_io.h"
#include "fleetpick/warehouse/ros_map.h"

namespace fleetpick {

Result<Warehouse> load_site_warehouse(const LayoutSection& layout) {
  Result<Warehouse> warehouse = Error{"no layout"};
  switch (layout.source) {
    case LayoutSource::kGenerate:
      warehouse = generate_layout(layout.generate);
      break;
    case LayoutSource::kFolder:
      warehouse = load_layout(layout.path);
      break;
    case LayoutSource::kRosMap: {
      RosMapSources sources;
      sources.map_yaml = layout.path;
      sources.fiducials = layout.fiducials;
      sources.bins = layout.bins;
      sources.stations = layout.stations;
      if (!layout.slotting_csv.empty()) sources.slotting = layout.slotting_csv;
      warehouse = import_ros_map(sources);
      break;
    }
  }
  if (!warehouse) return warehouse.error();
  if (warehouse->slotting.all().empty()) {
    if (auto st = generate_slotting(*warehouse, layout.slotting); !st) return st.error();
  }
  return warehouse;
}

}  // namespace fleetpick
