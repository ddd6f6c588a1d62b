#include "fleetpick/warehouse/summary.h"

#include <fmt/format.h>

#include <algorithm>
#include <set>
#include <utility>

namespace fleetpick {

double union_area(const std::vector<Rect>& rects, const Rect& clip) {
  std::vector<Rect> r;
  for (const Rect& x : rects) {
    Rect c{std::max(x.min_x, clip.min_x), std::max(x.min_y, clip.min_y),
           std::min(x.max_x, clip.max_x), std::min(x.max_y, clip.max_y)};
    if (c.min_x < c.max_x && c.min_y < c.max_y) r.push_back(c);
  }
  std::vector<double> xs;
  for (const Rect& x : r) {
    xs.push_back(x.min_x);
    xs.push_back(x.max_x);
  }
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  // Sweep over x slabs; in each, the union length of the y intervals.
  double area = 0;
  std::vector<std::pair<double, double>> spans;
  for (size_t i = 0; i + 1 < xs.size(); ++i) {
    const double x0 = xs[i], x1 = xs[i + 1];
    spans.clear();
    for (const Rect& x : r)
      if (x.min_x <= x0 && x.max_x >= x1) spans.emplace_back(x.min_y, x.max_y);
    std::sort(spans.begin(), spans.end());
    double covered = 0, lo = 0, hi = 0;
    bool open = false;
    for (auto [a, b] : spans) {
      if (!open || a > hi) {
        if (open) covered += hi - lo;
        lo = a;
        hi = b;
        open = true;
      } else {
        hi = std::max(hi, b);
      }
    }
    if (open) covered += hi - lo;
    area += covered * (x1 - x0);
  }
  return area;
}

LayoutSummary summarize(const Warehouse& w) {
  LayoutSummary s;
  s.name = w.name;
  s.bounds = w.bounds;
  s.aisles = w.aisles.size();
  std::set<std::pair<int, int>> faces;
  for (const BinLocation& b : w.bins.all()) faces.emplace(b.code.aisle, b.code.bay);
  s.bay_faces = faces.size();
  s.bins = w.bins.size();
  s.skus = w.slotting.skus().size();
  std::set<std::string_view> slotted;
  for (const SlotEntry& e : w.slotting.all()) slotted.insert(e.bin);
  s.slotted_bins = slotted.size();
  s.fiducials = w.fiducials.size();
  s.shelves = w.shelves.size();
  s.induction_stations = w.stations_of(StationKind::kInduction).size();
  s.packing_stations = w.stations_of(StationKind::kPacking).size();
  s.charging_stations = w.stations_of(StationKind::kCharging).size();
  s.total_area_m2 = w.bounds.area();
  s.has_raster = w.raster.has_value();
  std::vector<Rect> blocked = w.shelves;
  blocked.insert(blocked.end(), w.walls.begin(), w.walls.end());
  blocked.insert(blocked.end(), w.obstacles.begin(), w.obstacles.end());
  if (w.raster) {
    const RasterMap& m = *w.raster;
    const size_t free_cells =
        static_cast<size_t>(std::count(m.cells.begin(), m.cells.end(), int8_t{0}));
    // Rect geometry drawn over a raster is subtracted too (approximately:
    // assuming it lies on free pixels).
    s.free_area_m2 =
        std::max(0.0, free_cells * m.resolution * m.resolution - union_area(blocked, w.bounds));
  } else {
    s.free_area_m2 = s.total_area_m2 - union_area(blocked, w.bounds);
  }
  return s;
}

std::string format_summary(const LayoutSummary& s) {
  std::string out;
  const auto line = [&](std::string_view key, const std::string& value) {
    fmt::format_to(std::back_inserter(out), "{:<20} {}\n", key, value);
  };
  line("layout", s.name);
  line("size", fmt::format("{:.1f} m x {:.1f} m (x {:.1f}..{:.1f}, y {:.1f}..{:.1f})",
                           s.bounds.width(), s.bounds.height(), s.bounds.min_x, s.bounds.max_x,
                           s.bounds.min_y, s.bounds.max_y));
  line("base map", s.has_raster ? "SLAM raster" : "rectangles");
  line("aisles", fmt::format("{}", s.aisles));
  line("shelves", fmt::format("{}", s.shelves));
  line("bay faces", fmt::format("{}", s.bay_faces));
  line("bins", fmt::format("{}", s.bins));
  line("SKUs", fmt::format("{} (in {} bins)", s.skus, s.slotted_bins));
  line("fiducials", fmt::format("{}", s.fiducials));
  line("stations", fmt::format("{} induction, {} packing, {} charging", s.induction_stations,
                               s.packing_stations, s.charging_stations));
  line("total area", fmt::format("{:.1f} m2", s.total_area_m2));
  const double pct = s.total_area_m2 > 0 ? 100 * s.free_area_m2 / s.total_area_m2 : 0;
  line("free area", fmt::format("{:.1f} m2 ({:.1f}%)", s.free_area_m2, pct));
  return out;
}

}  // namespace fleetpick
