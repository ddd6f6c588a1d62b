// Small hand-built warehouses and grids for the routing tests. Nothing here
// uses the layout generator: each test states its geometry.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "fleetpick/routing/routing.h"

namespace fleetpick::routing_test {

// A free grid of width x height cells of `resolution` metres, origin (0, 0).
inline OccupancyGrid open_grid(int width, int height, double resolution = 0.5) {
  return OccupancyGrid(Point2{0, 0}, resolution, width, height);
}

// Blocks every cell of the grid except those listed.
inline void keep_only(OccupancyGrid& grid, const std::vector<Cell>& free_cells) {
  for (int row = 0; row < grid.height(); ++row)
    for (int col = 0; col < grid.width(); ++col) grid.set_blocked(Cell{col, row}, true);
  for (Cell c : free_cells) grid.set_blocked(c, false);
}

// Adds a fiducial (yaw 0); the test fails loudly if the id is a duplicate.
inline void add_fiducial(Warehouse& w, uint32_t id, double x, double y) {
  const Status st = w.fiducials.add(Fiducial{FiducialId{id}, Pose::from_xy_yaw(x, y, 0)});
  if (!st.ok()) throw std::runtime_error(st.error().message);
}

inline void add_station(Warehouse& w, std::string name, StationKind kind, uint32_t fiducial) {
  w.stations.push_back(Station{std::move(name), kind, FiducialId{fiducial}});
}

}  // namespace fleetpick::routing_test
