// SVG rendering of a warehouse for people: shelves, aisle corridors labelled
// with their numbers, fiducials as dots, stations as labelled symbols by kind
// (induction: green square, packing: blue diamond, charging: orange
// triangle), walls and obstacles, the SLAM raster (occupied and unknown
// areas as merged rectangles), a title, a legend and a scale bar in metres.
// The y axis is flipped so the front of the warehouse (low y) is at the bottom.
// Elements carry a class attribute (shelf, aisle, aisle-label, fiducial,
// station, wall, obstacle, occupied, unknown, scale-bar, legend) so that tools
// and tests can find them. Pure; thread-safe.
#pragma once

#include <string>

#include "fleetpick/warehouse/model.h"

namespace fleetpick {

struct RenderOptions {
  // 0: fit the longer side of the map into about 1200 px.
  double pixels_per_metre = 0;
  bool show_fiducials = true;
  bool show_station_labels = true;
  // Empty: the warehouse name.
  std::string title;
};

std::string render_svg(const Warehouse& warehouse, const RenderOptions& options = {});

}  // namespace fleetpick
