// Routing: travel distances through free space.
//
// An OccupancyGrid rasterises the warehouse (shelves, walls, obstacles, and a
// SLAM raster if present) at a configurable resolution (default 0.5 m). A cell
// is blocked if any blocked geometry overlaps its interior.
//
// Paths are 8-connected through free cells, a straight step costing one cell
// and a diagonal step sqrt(2) cells; a diagonal step may not cut the corner of
// a blocked cell. A point maps to the cell that contains it. Distances are in
// metres, symmetric, and exact for that graph. (Searches add up costs in
// integer fixed point, 2^30 units per cell, so results are bit-for-bit
// symmetric and independent of search order; the diagonal cost is off from
// sqrt(2) by < 1e-9 relative, far below the float output precision.)
//
// Rasterisation (docs/routing.md): a shelf, wall or obstacle rectangle blocks
// every cell whose interior it overlaps (touching an edge does not block; a
// zero-thickness rectangle blocks the cells it touches). A SLAM raster blocks
// a cell if any occupied pixel overlaps the cell's interior, or if free pixels
// cover less than half of the cell (unknown space and space outside the
// raster count as not free).
//
// DistanceOracle answers site-to-site queries (sites are a fixed list of
// points, normally the fiducials in FiducialTable order) in O(1) after the
// first query touching a site: it caches, per site, the distances to all other
// sites (one Dijkstra each), under a memory bound, evicting least recently
// used rows. It never stores all pairs unless they fit the bound.
// Thread safety: OccupancyGrid const methods and the free functions may be
// called concurrently on a shared grid. DistanceOracle is not thread-safe (even
// distance() updates the cache); use one per thread, or warm it with
// warm_parallel() (which uses worker threads internally) and then query it from
// one thread.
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
  // All cells free. REQUIRES resolution > 0, width >= 0, height >= 0.
  OccupancyGrid(Point2 origin, double resolution, int width, int height);

  // Cells cover warehouse.bounds (the last column/row may extend past it when
  // the extent is not a multiple of the resolution). REQUIRES resolution > 0.
  static OccupancyGrid from_warehouse(const Warehouse& warehouse, double resolution = 0.5);

  double resolution() const { return resolution_; }
  Point2 origin() const { return origin_; }
  int width() const { return width_; }
  int height() const { return height_; }
  bool in_bounds(Cell c) const {
    return c.col >= 0 && c.row >= 0 && c.col < width_ && c.row < height_;
  }
  bool is_free(Cell c) const { return in_bounds(c) && !blocked_[index(c)]; }
  void set_blocked(Cell c, bool blocked) { blocked_[index(c)] = blocked; }
  // Blocks every cell whose interior overlaps r.
  void block_rect(const Rect& r);
  // The cell containing p (a point on a shared edge belongs to the cell above
  // / to the right; the map's own right and top edges belong to the last
  // cell), or nullopt outside the grid.
  std::optional<Cell> cell_of(Point2 p) const;
  Point2 center_of(Cell c) const;
  size_t index(Cell c) const { return static_cast<size_t>(c.row) * width_ + c.col; }
  Cell cell_at(size_t index) const {
    return Cell{static_cast<int>(index % width_), static_cast<int>(index / width_)};
  }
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

// Distances in metres from one source cell to every cell, indexed by
// grid.index() (+inf if unreachable or blocked; all +inf if the source is
// blocked or outside the grid). Exact 8-connected Dijkstra, no corner cutting.
std::vector<float> distance_field(const OccupancyGrid& grid, Cell source);

// Shortest path length between two points (between the centres of the cells
// that hold them, so 0 within one cell), or an error if either is outside the
// map or in a blocked cell, or no path exists. The field's Dijkstra, stopped
// at the goal (faster here than heap-based A*); equals the distance_field()
// value exactly. One search per call: for repeated queries use DistanceOracle.
Result<double> shortest_distance(const OccupancyGrid& grid, Point2 from, Point2 to);

// The most grid cells a site may need: a grid costs about 1 byte per cell plus
// about 9 bytes of search scratch per worker thread, so 50 million cells stay
// near 1 GB with two workers. A 1 km x 1 km site at 0.5 m needs 4 million.
inline constexpr double kMaxGridCells = 50e6;

// Ok when a grid over `bounds` at `resolution` stays within kMaxGridCells, or
// an error naming `source`, the size and the cells it would need. Call it
// before OccupancyGrid::from_warehouse on bounds that come from user input.
Status check_grid_size(const Rect& bounds, double resolution, std::string_view source);

// Checks that every fiducial and station lies in a free cell and can be
// reached from every induction and packing station. Errors name the fiducial
// id (and the station name) and what is wrong; `source` (a file or layout
// name) prefixes each message. All problems are reported, one per line (at
// most 20 lines, then a count of the rest). One search per induction/packing
// station. A station whose fiducial is not in the table is an error too.
Status validate_reachability(const Warehouse& warehouse, const OccupancyGrid& grid,
                             std::string_view source);

class DistanceOracle {
 public:
  // REQUIRES: grid outlives the oracle and is not modified while it exists
  // (cached rows would go stale; the oracle snapshots the free cells).
  // memory_budget_bytes bounds the cached rows (default 512 MiB): at most
  // max(1, budget / row_bytes()) rows are kept. Search scratch (about 9 bytes
  // per grid cell, per worker thread) is not part of the budget.
  DistanceOracle(const OccupancyGrid& grid, std::vector<Point2> sites,
                 size_t memory_budget_bytes = size_t{512} << 20);
  ~DistanceOracle();
  DistanceOracle(DistanceOracle&&) noexcept;
  DistanceOracle(const DistanceOracle&) = delete;
  DistanceOracle& operator=(const DistanceOracle&) = delete;
  DistanceOracle& operator=(DistanceOracle&&) = delete;

  size_t site_count() const { return sites_.size(); }
  Point2 site(size_t i) const { return sites_[i]; }
  // Metres between sites a and b; nullopt if unreachable (or a site is not in
  // free space). REQUIRES a, b < site_count().
  std::optional<double> distance(size_t a, size_t b);
  // Fills rows for the given sites now, as if each were queried in order: the
  // cache ends up holding (at most max_rows()) the most recently listed ones.
  // Rows that this call would evict again are not computed.
  void warm(const std::vector<size_t>& sites);
  // Same final state and values as warm(sites), computing rows on `threads`
  // threads (the calling thread is one; threads <= 0 means one per hardware
  // thread). Distances are deterministic, so results never depend on threads.
  void warm_parallel(const std::vector<size_t>& sites, int threads);

  size_t cached_rows() const { return lru_.size(); }
  // Bytes held by cached rows: cached_rows() * row_bytes().
  size_t memory_bytes() const;
  // One cached row: site_count() floats plus bookkeeping.
  size_t row_bytes() const { return row_bytes_; }
  size_t max_rows() const { return max_rows_; }
  uint64_t rows_computed() const { return rows_computed_; }

 private:
  struct Engine;  // snapshot of the grid, site cells and search scratch

  const std::vector<float>& row(size_t site);
  void touch(size_t site);
  void insert_row(size_t site, std::unique_ptr<std::vector<float>> row);

  const OccupancyGrid& grid_;
  std::vector<Point2> sites_;
  std::vector<std::optional<Cell>> site_cells_;
  size_t budget_bytes_;
  std::vector<std::unique_ptr<std::vector<float>>> rows_;  // by site, null if not cached
  std::list<size_t> lru_;                                  // most recent first
  std::vector<std::list<size_t>::iterator> lru_pos_;
  uint64_t rows_computed_ = 0;
  size_t row_bytes_ = 0;
  size_t max_rows_ = 1;
  std::unique_ptr<Engine> engine_;
};

}  // namespace fleetpick
