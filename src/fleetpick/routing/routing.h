// Routing: travel distances through free space.
//
// An OccupancyGrid rasterises the warehouse (shelves, walls, obstacles, and a
// SLAM raster if present) at a configurable resolution (default 0.5 m). A cell
// is blocked if any blocked geometry overlaps its interior.
//
// Paths are 8-connected through free cells, a straight step costing one cell
// and a diagonal step sqrt(2) cells; a diagonal step may not cut the corner of
// a blocked cell. A point maps to the cell that contains it. Distances are in
// metres, symmetric, and exact for that graph.
//
// DistanceOracle answers site-to-site queries (sites are a fixed list of
// points, normally the fiducials in FiducialTable order) in O(1) after the
// first query touching a site: it caches, per site, the distances to all other
// sites (one Dijkstra each), under a memory bound, evicting least recently
// used rows. It never stores all pairs unless they fit the bound.
// Thread safety: none; use one oracle per thread (the grid may be shared).
#pragma once

#include <cstdint>
#include <list>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/geometry/geometry.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

struct Cell {
  int col = 0, row = 0;
  friend bool operator==(const Cell&, const Cell&) = default;
};

class OccupancyGrid {
 public:
  OccupancyGrid(Point2 origin, double resolution, int width, int height);

  static OccupancyGrid from_warehouse(const Warehouse& warehouse, double resolution = 0.5);

  double resolution() const { return resolution_; }
  Point2 origin() const { return origin_; }
  int width() const { return width_; }
  int height() const { return height_; }
  bool in_bounds(Cell c) const { return c.col >= 0 && c.row >= 0 && c.col < width_ && c.row < height_; }
  bool is_free(Cell c) const { return in_bounds(c) && !blocked_[index(c)]; }
  void set_blocked(Cell c, bool blocked) { blocked_[index(c)] = blocked; }
  // Blocks every cell whose interior overlaps r.
  void block_rect(const Rect& r);
  std::optional<Cell> cell_of(Point2 p) const;
  Point2 center_of(Cell c) const;
  size_t index(Cell c) const { return static_cast<size_t>(c.row) * width_ + c.col; }
  Cell cell_at(size_t index) const { return Cell{static_cast<int>(index % width_), static_cast<int>(index / width_)}; }
  size_t cell_count() const { return blocked_.size(); }
  size_t free_cell_count() const;
  // Free area (m^2) of the cells whose centres lie within radius of p.
  double free_area_within(Point2 p, double radius) const;

 private:
  Point2 origin_;
  double resolution_;
  int width_, height_;
  std::vector<uint8_t> blocked_;
};

// Distances in metres from one source cell to every cell (+inf if
// unreachable or blocked). Exact 8-connected Dijkstra, no corner cutting.
std::vector<float> distance_field(const OccupancyGrid& grid, Cell source);

// Shortest path length between two points, or an error if either is outside
// free space or no path exists. One search per call: for repeated queries use
// DistanceOracle.
Result<double> shortest_distance(const OccupancyGrid& grid, Point2 from, Point2 to);

// Checks that every fiducial and station lies in a free cell and can be
// reached from every induction and packing station. Errors name the fiducial
// id (and the station name) and what is wrong; `source` (a file or layout
// name) prefixes each message.
Status validate_reachability(const Warehouse& warehouse, const OccupancyGrid& grid,
                             std::string_view source);

class DistanceOracle {
 public:
  // REQUIRES: grid outlives the oracle.
  // memory_budget_bytes bounds the cached rows (default 512 MiB).
  DistanceOracle(const OccupancyGrid& grid, std::vector<Point2> sites,
                 size_t memory_budget_bytes = size_t{512} << 20);

  size_t site_count() const { return sites_.size(); }
  Point2 site(size_t i) const { return sites_[i]; }
  // Metres between sites a and b; nullopt if unreachable (or a site is not in
  // free space). REQUIRES a, b < site_count().
  std::optional<double> distance(size_t a, size_t b);
  // Fills rows for the given sites now (e.g. in parallel by several oracles
  // is not supported: call once, before simulation, on one thread).
  void warm(const std::vector<size_t>& sites);

  size_t cached_rows() const { return lru_.size(); }
  size_t memory_bytes() const;
  uint64_t rows_computed() const { return rows_computed_; }

 private:
  const std::vector<float>& row(size_t site);

  const OccupancyGrid& grid_;
  std::vector<Point2> sites_;
  std::vector<std::optional<Cell>> site_cells_;
  size_t budget_bytes_;
  std::vector<std::unique_ptr<std::vector<float>>> rows_;  // by site, null if not cached
  std::list<size_t> lru_;                                  // most recent first
  std::vector<std::list<size_t>::iterator> lru_pos_;
  uint64_t rows_computed_ = 0;
};

}  // namespace fleetpick
