// A summary of a warehouse for `fleetpick layout show`: counts of aisles, bay
// faces, bins, SKUs, fiducials and stations, and areas in m^2.
// Free area: for a SLAM raster, the free pixels; otherwise the bounds minus the
// union of shelves, walls and obstacles (overlaps counted once).
// Pure; thread-safe.
#pragma once

#include <string>

#include "fleetpick/geometry/geometry.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

struct LayoutSummary {
  std::string name;
  Rect bounds;
  size_t aisles = 0;
  size_t bay_faces = 0;  // distinct shelf locations (aisle, bay) in the bin table
  size_t bins = 0;
  size_t skus = 0;
  size_t slotted_bins = 0;  // bins holding at least one SKU
  size_t fiducials = 0;
  size_t shelves = 0;
  size_t induction_stations = 0;
  size_t packing_stations = 0;
  size_t charging_stations = 0;
  double total_area_m2 = 0;
  double free_area_m2 = 0;
  bool has_raster = false;
};

LayoutSummary summarize(const Warehouse& warehouse);

// Area of the union of rects, each clipped to `clip`.
double union_area(const std::vector<Rect>& rects, const Rect& clip);

// A two-column table, one "key  value" line per field.
std::string format_summary(const LayoutSummary& summary);

}  // namespace fleetpick
