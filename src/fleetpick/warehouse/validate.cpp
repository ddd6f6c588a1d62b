#include "fleetpick/warehouse/validate.h"

#include <fmt/format.h>

#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace fleetpick {

namespace {

constexpr size_t kMaxReportedProblems = 20;

std::string point_text(Point2 p) { return fmt::format("({:.2f}, {:.2f})", p.x, p.y); }

std::string rect_text(const Rect& r) {
  return fmt::format("({:.2f}, {:.2f})-({:.2f}, {:.2f})", r.min_x, r.min_y, r.max_x, r.max_y);
}

// Why p is not free, or empty if it is.
std::string blocked_reason(const Warehouse& w, Point2 p) {
  if (!w.bounds.contains(p))
    return fmt::format("is outside the map bounds {}", rect_text(w.bounds));
  for (auto [rects, what] : {std::pair{&w.shelves, "shelf"}, std::pair{&w.walls, "wall"},
                             std::pair{&w.obstacles, "obstacle"}}) {
    for (size_t i = 0; i < rects->size(); ++i)
      if ((*rects)[i].contains(p))
        return fmt::format("is inside {} {} {}, not in free space", what, i + 1,
                           rect_text((*rects)[i]));
  }
  if (w.raster) {
    const RasterMap& m = *w.raster;
    const double fc = std::floor((p.x - m.origin.x) / m.resolution);
    const double fr = std::floor((p.y - m.origin.y) / m.resolution);
    if (fc < 0 || fr < 0 || fc >= m.width || fr >= m.height)
      return fmt::format("is outside the map raster");
    const int col = static_cast<int>(fc), row = static_cast<int>(fr);
    const int8_t v = m.at(col, row);
    if (v == -1)
      return fmt::format(
          "is on unknown space in the map (pixel column {}, row {} from the "
          "bottom), not in free space",
          col, row);
    if (v != 0)
      return fmt::format(
          "is on an occupied pixel of the map (column {}, row {} from the bottom, "
          "occupancy {}), not in free space",
          col, row, v);
  }
  return {};
}

// Overlap with an area, beyond a millimetre of rounding: corridors and
// shelves that only share an edge do not overlap.
bool overlaps(const Rect& a, const Rect& b) {
  constexpr double kSlack = 1e-3;
  return std::min(a.max_x, b.max_x) - std::max(a.min_x, b.min_x) > kSlack &&
         std::min(a.max_y, b.max_y) - std::max(a.min_y, b.min_y) > kSlack;
}

// An aisle's corridor is the free space between its two shelf faces: the
// traffic model takes its width for lanes and its length for the queue.
void check_aisles(const Warehouse& w, const std::function<void(std::string)>& problem) {
  std::map<int, size_t> first_of;
  for (size_t i = 0; i < w.aisles.size(); ++i) {
    const Aisle& a = w.aisles[i];
    if (a.number < 1) {
      problem(fmt::format("aisle {}: expected a number >= 1 (as in bin codes)", a.number));
      continue;
    }
    if (!first_of.emplace(a.number, i).second) {
      problem(fmt::format("aisle {} is given twice", a.number));
      continue;
    }
    const Rect& c = a.corridor;
    const bool inside = c.min_x >= w.bounds.min_x - 1e-3 && c.min_y >= w.bounds.min_y - 1e-3 &&
                        c.max_x <= w.bounds.max_x + 1e-3 && c.max_y <= w.bounds.max_y + 1e-3;
    if (!inside)
      problem(fmt::format("aisle {}'s corridor {} leaves the map bounds {}", a.number, rect_text(c),
                          rect_text(w.bounds)));
    for (auto [rects, what] : {std::pair{&w.shelves, "shelf"}, std::pair{&w.walls, "wall"},
                               std::pair{&w.obstacles, "obstacle"}}) {
      for (size_t k = 0; k < rects->size(); ++k)
        if (overlaps(c, (*rects)[k]))
          problem(fmt::format(
              "aisle {}'s corridor {} overlaps {} {} {}: a corridor is the free space between "
              "its shelf faces",
              a.number, rect_text(c), what, k + 1, rect_text((*rects)[k])));
    }
    for (size_t j = 0; j < i; ++j)
      if (w.aisles[j].number >= 1 && overlaps(c, w.aisles[j].corridor))
        problem(fmt::format("aisles {} and {} overlap: {} and {}", w.aisles[j].number, a.number,
                            rect_text(w.aisles[j].corridor), rect_text(c)));
  }
}

}  // namespace

Status validate_geometry(const Warehouse& w, std::string_view source) {
  std::vector<std::string> problems;
  const auto problem = [&](std::string text) {
    problems.push_back(fmt::format("{}: {}", source, text));
  };
  if (w.fiducials.size() == 0) problem("the fiducial table is empty");
  if (w.bins.size() == 0) problem("the bin table is empty");
  if (w.stations_of(StationKind::kInduction).empty())
    problem("no induction station (stations need at least one of kind induction)");
  if (w.stations_of(StationKind::kPacking).empty())
    problem("no packing station (stations need at least one of kind packing)");

  std::map<size_t, std::vector<const Station*>> stations_at;
  std::set<std::string_view> names;
  for (const Station& s : w.stations) {
    if (!names.insert(s.name).second) problem(fmt::format("duplicate station name '{}'", s.name));
    if (auto i = w.fiducials.index_of(s.fiducial))
      stations_at[*i].push_back(&s);
    else
      problem(fmt::format("station '{}' refers to fiducial {}, which is not in the fiducial table",
                          s.name, s.fiducial.value));
  }
  for (const BinLocation& b : w.bins.all()) {
    if (!w.fiducials.index_of(b.fiducial))
      problem(fmt::format("bin '{}' refers to fiducial {}, which is not in the fiducial table",
                          b.code.str(), b.fiducial.value));
  }
  for (const SlotEntry& e : w.slotting.all()) {
    if (!w.bins.find(e.bin))
      problem(fmt::format("SKU '{}' is slotted in bin '{}', which is not in the bin table", e.sku,
                          e.bin));
  }
  check_aisles(w, problem);
  const auto& fiducials = w.fiducials.all();
  for (size_t i = 0; i < fiducials.size(); ++i) {
    const Point2 p = fiducials[i].pose.position2d();
    std::string reason = blocked_reason(w, p);
    if (reason.empty()) continue;
    std::string who = fmt::format("fiducial {}", fiducials[i].id.value);
    who += w.origins.of_fiducial(fiducials[i].id.value, source);
    if (auto it = stations_at.find(i); it != stations_at.end())
      for (size_t k = 0; k < it->second.size(); ++k)
        who += fmt::format("{}'{}'", k == 0 ? " of station " : ", ", it->second[k]->name);
    problem(fmt::format("{} at {} {}", who, point_text(p), reason));
  }

  if (problems.empty()) return Status::Ok();
  std::string message;
  for (size_t k = 0; k < problems.size() && k < kMaxReportedProblems; ++k)
    message += (k == 0 ? "" : "\n") + problems[k];
  if (problems.size() > kMaxReportedProblems)
    message += fmt::format("\n{}: ... and {} more problems", source,
                           problems.size() - kMaxReportedProblems);
  return Error{message};
}

}  // namespace fleetpick
