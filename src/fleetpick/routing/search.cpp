// Single-source fields and point-to-point searches.

#include "fleetpick/routing/search.h"

#include <fmt/format.h>

#include <algorithm>

namespace fleetpick {

namespace routing_internal {

PaddedGrid::PaddedGrid(const OccupancyGrid& grid)
    : grid_(&grid), stride_(int64_t{grid.width()} + 2) {
  free_.assign(static_cast<size_t>(stride_) * static_cast<size_t>(grid.height() + 2), 0);
  for (int row = 0; row < grid.height(); ++row) {
    for (int col = 0; col < grid.width(); ++col) {
      const Cell c{col, row};
      free_[index(c)] = grid.is_free(c) ? 1 : 0;
    }
  }
}

void RingQueue::grow() {
  const size_t n = tail_ - head_;
  std::vector<QueueEntry> bigger(std::max<size_t>(1024, 2 * buf_.size()));
  for (size_t i = 0; i < n; ++i) {
    bigger[i] = buf_[(head_ + i) & mask_];
  }
  buf_ = std::move(bigger);
  mask_ = buf_.size() - 1;
  head_ = 0;
  tail_ = n;
}

SearchScratch& thread_scratch() {
  thread_local SearchScratch scratch;
  return scratch;
}

}  // namespace routing_internal

namespace ri = routing_internal;

std::vector<float> distance_field(const OccupancyGrid& grid, Cell source) {
  std::vector<float> out(grid.cell_count(), std::numeric_limits<float>::infinity());
  if (!grid.is_free(source)) {
    return out;
  }
  const ri::PaddedGrid padded(grid);
  ri::SearchScratch& scratch = ri::thread_scratch();
  ri::dijkstra(padded, padded.index(source), scratch, [](uint32_t) { return true; });
  const double res = grid.resolution();
  for (int row = 0; row < grid.height(); ++row) {
    const uint64_t* d = &scratch.dist[padded.index(Cell{0, row})];
    float* o = &out[grid.index(Cell{0, row})];
    for (int col = 0; col < grid.width(); ++col) {
      o[col] = ri::to_metres_float(d[col], res);
    }
  }
  return out;
}

namespace {

std::string point_text(Point2 p) { return fmt::format("({:.2f}, {:.2f})", p.x, p.y); }

}  // namespace

Result<double> shortest_distance(const OccupancyGrid& grid, Point2 from, Point2 to) {
  for (const Point2 p : {from, to}) {
    const auto cell = grid.cell_of(p);
    if (!cell) {
      return Error{fmt::format("point {} is outside the map", point_text(p))};
    }
    if (!grid.is_free(*cell)) {
      return Error{fmt::format("point {} is in a blocked cell ({}, {}) at {} m resolution",
                               point_text(p), cell->col, cell->row, grid.resolution())};
    }
  }
  const Cell start = *grid.cell_of(from), goal = *grid.cell_of(to);
  if (start == goal) {
    return 0.0;
  }

  // Dijkstra stopped at the goal: with two cost queues instead of a heap it
  // beats heap-based A* even when it explores more cells, and it gives the
  // distance_field() value by construction.
  const ri::PaddedGrid padded(grid);
  const uint32_t goal_index = padded.index(goal);
  ri::SearchScratch& scratch = ri::thread_scratch();
  bool reached = false;
  ri::dijkstra(padded, padded.index(start), scratch, [&](uint32_t i) {
    reached = i == goal_index;
    return !reached;
  });
  if (reached) {
    return ri::to_metres(scratch.dist[goal_index], grid.resolution());
  }
  return Error{fmt::format("no path from {} to {}", point_text(from), point_text(to))};
}

}  // namespace fleetpick
