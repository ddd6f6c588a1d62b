// validate_reachability: every fiducial in free space and reachable from every
// induction and packing station.

#include <fmt/format.h>

#include <map>
#include <string>
#include <vector>

#include "fleetpick/routing/search.h"

namespace fleetpick {

namespace ri = routing_internal;

namespace {

constexpr size_t kMaxReportedProblems = 20;

std::string point_text(Point2 p) { return fmt::format("({:.2f}, {:.2f})", p.x, p.y); }

std::string rect_text(const Rect& r) {
  return fmt::format("({:.2f}, {:.2f})-({:.2f}, {:.2f})", r.min_x, r.min_y, r.max_x, r.max_y);
}

// Names the geometry that blocks p's cell, for a message a person can act on.
std::string blocked_reason(const Warehouse& w, const OccupancyGrid& grid, Point2 p, Cell c) {
  const auto inside = [&](const std::vector<Rect>& rects, std::string_view what) -> std::string {
    for (size_t i = 0; i < rects.size(); ++i) {
      if (rects[i].contains(p)) {
        return fmt::format("is inside {} {} {}, not in free space", what, i + 1,
                           rect_text(rects[i]));
      }
    }
    return {};
  };
  for (auto [rects, what] : {std::pair{&w.shelves, "shelf"}, std::pair{&w.walls, "wall"},
                             std::pair{&w.obstacles, "obstacle"}}) {
    if (auto reason = inside(*rects, what); !reason.empty()) {
      return reason;
    }
  }
  return fmt::format(
      "is not in free space: its grid cell ({}, {}) at {} m resolution is blocked (a shelf, "
      "wall, obstacle or occupied/unknown map area overlaps it)",
      c.col, c.row, grid.resolution());
}

}  // namespace

Status validate_reachability(const Warehouse& warehouse, const OccupancyGrid& grid,
                             std::string_view source) {
  const ri::PaddedGrid padded(grid);
  const std::vector<Fiducial>& fiducials = warehouse.fiducials.all();
  std::vector<std::string> problems;

  // Which stations stand on each fiducial, for the messages.
  std::map<size_t, std::vector<const Station*>> stations_at;
  for (const Station& s : warehouse.stations) {
    if (auto i = warehouse.fiducials.index_of(s.fiducial)) {
      stations_at[*i].push_back(&s);
    } else {
      problems.push_back(
          fmt::format("{}: station '{}' refers to fiducial {}, which is not in the fiducial table",
                      source, s.name, s.fiducial.value));
    }
  }
  const auto describe = [&](size_t i) {
    std::string text = fmt::format("fiducial {}", fiducials[i].id.value);
    text += warehouse.origins.of_fiducial(fiducials[i].id.value, source);
    if (auto it = stations_at.find(i); it != stations_at.end()) {
      for (size_t k = 0; k < it->second.size(); ++k) {
        text += fmt::format("{}'{}'", k == 0 ? " of station " : ", ", it->second[k]->name);
      }
    }
    return text + " at " + point_text(fiducials[i].pose.position2d());
  };

  // Where each fiducial is; kNoCell if outside or blocked (already reported).
  std::vector<uint32_t> cell_index(fiducials.size(), ri::kNoCell);
  for (size_t i = 0; i < fiducials.size(); ++i) {
    const Point2 p = fiducials[i].pose.position2d();
    const auto cell = grid.cell_of(p);
    if (!cell) {
      const Point2 o = grid.origin();
      const Rect extent{o.x, o.y, o.x + grid.width() * grid.resolution(),
                        o.y + grid.height() * grid.resolution()};
      problems.push_back(
          fmt::format("{}: {} is outside the map {}", source, describe(i), rect_text(extent)));
    } else if (!grid.is_free(*cell)) {
      problems.push_back(
          fmt::format("{}: {} {}", source, describe(i), blocked_reason(warehouse, grid, p, *cell)));
    } else {
      cell_index[i] = padded.index(*cell);
    }
  }

  // One search per induction/packing station whose own fiducial is usable.
  std::vector<std::vector<const Station*>> unreachable_from(fiducials.size());
  ri::SearchScratch& scratch = ri::thread_scratch();
  for (const Station& s : warehouse.stations) {
    if (s.kind != StationKind::kInduction && s.kind != StationKind::kPacking) {
      continue;
    }
    const auto si = warehouse.fiducials.index_of(s.fiducial);
    if (!si || cell_index[*si] == ri::kNoCell) {
      continue;  // reported above
    }
    ri::dijkstra(padded, cell_index[*si], scratch, [](uint32_t) { return true; });
    for (size_t i = 0; i < fiducials.size(); ++i) {
      if (cell_index[i] != ri::kNoCell && scratch.dist[cell_index[i]] == ri::kUnreached) {
        unreachable_from[i].push_back(&s);
      }
    }
  }
  for (size_t i = 0; i < fiducials.size(); ++i) {
    const auto& from = unreachable_from[i];
    if (from.empty()) {
      continue;
    }
    std::string names;
    for (size_t k = 0; k < from.size(); ++k) {
      names += fmt::format("{}'{}'", k == 0 ? "" : ", ", from[k]->name);
    }
    problems.push_back(fmt::format("{}: {} cannot be reached from station{} {}", source,
                                   describe(i), from.size() == 1 ? "" : "s", names));
  }

  if (problems.empty()) {
    return Status::Ok();
  }
  std::string message;
  for (size_t k = 0; k < problems.size() && k < kMaxReportedProblems; ++k) {
    message += (k == 0 ? "" : "\n") + problems[k];
  }
  if (problems.size() > kMaxReportedProblems) {
    message += fmt::format("\n{}: ... and {} more problems", source,
                           problems.size() - kMaxReportedProblems);
  }
  return Error{message};
}

}  // namespace fleetpick
