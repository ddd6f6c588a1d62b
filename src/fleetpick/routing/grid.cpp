// OccupancyGrid: construction and rasterisation of a Warehouse.

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <utility>
#include <vector>

#include "fleetpick/routing/routing.h"

namespace fleetpick {

namespace {

// Coordinates are divided by the resolution; values this close to a cell
// boundary count as on it, so 4.0 / 0.5 computed as 7.9999999 is still 8.
constexpr double kEps = 1e-9;

int cells_for(double extent, double resolution) {
  if (!(extent > 0)) {
    return 0;
  }
  return static_cast<int>(std::ceil(extent / resolution - kEps));
}

// Clamps a cell coordinate (in cells, possibly huge or negative) to int range
// before any cast, so wild rectangles cannot overflow.
int clamp_to_int(double v, int lo, int hi) {
  if (!(v >= lo)) {
    return lo;  // also NaN
  }
  if (v > hi) {
    return hi;
  }
  return static_cast<int>(v);
}

// The cells [first, last] (clamped to [0, n)) of a 1-D interval [lo, hi]
// given in cell units. A proper interval takes the cells whose open interior
// it overlaps; a degenerate one (zero thickness) the cells whose closed extent
// contains it, so a thin wall drawn on a cell edge still blocks both sides.
std::pair<int, int> cell_span(double lo, double hi, int n) {
  double first, last;
  if (hi - lo > kEps) {
    first = std::floor(lo + kEps);
    last = std::ceil(hi - kEps) - 1;
  } else if (hi - lo >= -kEps) {
    first = std::ceil(lo - kEps) - 1;
    last = std::floor(hi + kEps);
  } else {
    return {0, -1};
  }
  return {clamp_to_int(first, 0, n), clamp_to_int(last, -1, n - 1)};
}

// One axis of raster-to-grid overlap: for each pixel column (or row), the grid
// cells it overlaps and by how much (metres).
struct AxisOverlap {
  struct Piece {
    int cell;
    double length;
  };
  std::vector<size_t> begin;  // pixel i -> pieces[begin[i], begin[i+1])
  std::vector<Piece> pieces;
};

AxisOverlap axis_overlap(double raster_origin, double pixel, int pixels, double grid_origin,
                         double resolution, int cells) {
  AxisOverlap out;
  out.begin.reserve(static_cast<size_t>(pixels) + 1);
  for (int i = 0; i < pixels; ++i) {
    out.begin.push_back(out.pieces.size());
    const double p0 = raster_origin + i * pixel, p1 = p0 + pixel;
    const auto [first, last] =
        cell_span((p0 - grid_origin) / resolution, (p1 - grid_origin) / resolution, cells);
    for (int c = first; c <= last; ++c) {
      const double c0 = grid_origin + c * resolution, c1 = c0 + resolution;
      const double len = std::min(p1, c1) - std::max(p0, c0);
      if (len > kEps * resolution) {
        out.pieces.push_back({c, len});
      }
    }
  }
  out.begin.push_back(out.pieces.size());
  return out;
}

}  // namespace

OccupancyGrid::OccupancyGrid(Point2 origin, double resolution, int width, int height)
    : origin_(origin), resolution_(resolution), width_(width), height_(height) {
  assert(resolution > 0 && width >= 0 && height >= 0);
  blocked_.assign(static_cast<size_t>(width) * static_cast<size_t>(height), 0);
}

void OccupancyGrid::block_rect(const Rect& r) {
  const auto [c0, c1] =
      cell_span((r.min_x - origin_.x) / resolution_, (r.max_x - origin_.x) / resolution_, width_);
  const auto [r0, r1] =
      cell_span((r.min_y - origin_.y) / resolution_, (r.max_y - origin_.y) / resolution_, height_);
  for (int row = r0; row <= r1; ++row) {
    for (int col = c0; col <= c1; ++col) {
      blocked_[index(Cell{col, row})] = 1;
    }
  }
}

std::optional<Cell> OccupancyGrid::cell_of(Point2 p) const {
  const auto axis = [](double v, int n) -> std::optional<int> {
    if (!(v >= -kEps && v <= n + kEps)) {
      return std::nullopt;  // also rejects NaN
    }
    return std::clamp(static_cast<int>(std::floor(v)), 0, n - 1);
  };
  if (width_ == 0 || height_ == 0) {
    return std::nullopt;
  }
  const auto col = axis((p.x - origin_.x) / resolution_, width_);
  const auto row = axis((p.y - origin_.y) / resolution_, height_);
  if (!col || !row) {
    return std::nullopt;
  }
  return Cell{*col, *row};
}

Point2 OccupancyGrid::center_of(Cell c) const {
  return {origin_.x + (c.col + 0.5) * resolution_, origin_.y + (c.row + 0.5) * resolution_};
}

size_t OccupancyGrid::free_cell_count() const {
  return static_cast<size_t>(std::count(blocked_.begin(), blocked_.end(), uint8_t{0}));
}

double OccupancyGrid::free_area_within(Point2 p, double radius) const {
  if (!(radius >= 0) || width_ == 0 || height_ == 0) {
    return 0;
  }
  // Centres lie at (i + 0.5) * resolution, so only these columns/rows can qualify.
  const auto span = [&](double centre, double origin, int n) {
    const double lo = (centre - radius - origin) / resolution_ - 0.5;
    const double hi = (centre + radius - origin) / resolution_ - 0.5;
    return std::pair{clamp_to_int(std::ceil(lo - kEps), 0, n),
                     clamp_to_int(std::floor(hi + kEps), -1, n - 1)};
  };
  const auto [c0, c1] = span(p.x, origin_.x, width_);
  const auto [r0, r1] = span(p.y, origin_.y, height_);
  const double r2 = radius * radius * (1 + kEps);
  size_t count = 0;
  for (int row = r0; row <= r1; ++row) {
    for (int col = c0; col <= c1; ++col) {
      const Cell c{col, row};
      if (!blocked_[index(c)] && distance_squared(center_of(c), p) <= r2) {
        ++count;
      }
    }
  }
  return static_cast<double>(count) * resolution_ * resolution_;
}

Status check_grid_size(const Rect& bounds, double resolution, std::string_view source) {
  const double cells =
      std::ceil(bounds.width() / resolution) * std::ceil(bounds.height() / resolution);
  if (!(resolution > 0) || !std::isfinite(cells) || cells > kMaxGridCells)
    return Error{fmt::format(
        "{}: the site is {:.6g} m x {:.6g} m; at a routing resolution of {} m that is {:.3g} grid "
        "cells, over the limit of {:.3g}: shrink the bounds or coarsen the resolution",
        source, bounds.width(), bounds.height(), resolution, cells, kMaxGridCells)};
  return {};
}

OccupancyGrid OccupancyGrid::from_warehouse(const Warehouse& warehouse, double resolution) {
  assert(resolution > 0);
  const Rect& b = warehouse.bounds;
  OccupancyGrid grid(Point2{b.min_x, b.min_y}, resolution, cells_for(b.width(), resolution),
                     cells_for(b.height(), resolution));

  if (warehouse.raster && grid.width_ > 0 && grid.height_ > 0) {
    const RasterMap& m = *warehouse.raster;
    const AxisOverlap xs =
        axis_overlap(m.origin.x, m.resolution, m.width, grid.origin_.x, resolution, grid.width_);
    const AxisOverlap ys =
        axis_overlap(m.origin.y, m.resolution, m.height, grid.origin_.y, resolution, grid.height_);
    // Free area per cell, and occupied pixels block outright.
    std::vector<double> free_area(grid.cell_count(), 0.0);
    for (int prow = 0; prow < m.height; ++prow) {
      for (int pcol = 0; pcol < m.width; ++pcol) {
        const int8_t v = m.at(pcol, prow);
        if (v < 0) {
          continue;  // unknown: neither free nor blocking by itself
        }
        for (size_t j = ys.begin[prow]; j < ys.begin[prow + 1]; ++j) {
          for (size_t i = xs.begin[pcol]; i < xs.begin[pcol + 1]; ++i) {
            const size_t cell = grid.index(Cell{xs.pieces[i].cell, ys.pieces[j].cell});
            if (v > 0) {
              grid.blocked_[cell] = 1;
            } else {
              free_area[cell] += xs.pieces[i].length * ys.pieces[j].length;
            }
          }
        }
      }
    }
    const double half_cell = 0.5 * resolution * resolution * (1 - 1e-6);
    for (size_t i = 0; i < free_area.size(); ++i) {
      if (free_area[i] < half_cell) {
        grid.blocked_[i] = 1;
      }
    }
  }

  for (const Rect& r : warehouse.shelves) {
    grid.block_rect(r);
  }
  for (const Rect& r : warehouse.walls) {
    grid.block_rect(r);
  }
  for (const Rect& r : warehouse.obstacles) {
    grid.block_rect(r);
  }
  return grid;
}

}  // namespace fleetpick
