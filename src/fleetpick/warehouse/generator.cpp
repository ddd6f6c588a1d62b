#include "fleetpick/warehouse/generator.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

#include "fleetpick/core/rng.h"

namespace fleetpick {

namespace {

Status check_positive(double value, std::string_view name) {
  if (!(value > 0) || !std::isfinite(value))
    return Error{fmt::format("layout.generate.{}: expected a number > 0, got {}", name, value)};
  return {};
}

Status check_range(int value, int lo, int hi, std::string_view name, std::string_view why = "") {
  if (value < lo || value > hi)
    return Error{
        fmt::format("layout.generate.{}: expected {}..{}{}, got {}", name, lo, hi, why, value)};
  return {};
}

Status check_params(const LayoutParams& p) {
  for (auto [value, name] :
       {std::pair{p.bay_width_m, "bay_width"}, std::pair{p.shelf_depth_m, "shelf_depth"},
        std::pair{p.aisle_width_m, "aisle_width"},
        std::pair{p.front_cross_aisle_m, "front_cross_aisle"},
        std::pair{p.back_cross_aisle_m, "back_cross_aisle"},
        std::pair{p.middle_cross_aisle_m, "middle_cross_aisle_width"},
        std::pair{p.fiducial_offset_m, "fiducial_offset"},
        std::pair{p.station_zone_depth_m, "station_zone_depth"},
        std::pair{p.station_spacing_m, "station_spacing"},
        std::pair{p.charger_spacing_m, "charger_spacing"}}) {
    if (auto s = check_positive(value, name); !s) return s;
  }
  if (auto s = check_range(p.aisles, 1, 99, "aisles", " (bin codes have a 2-digit aisle)"); !s)
    return s;
  if (auto s = check_range(p.bays_per_side, 1, 499, "bays_per_side",
                           " (both sides share a 3-digit bay number, up to 999)");
      !s)
    return s;
  if (auto s = check_range(p.bins_per_face, 1, 26, "bins_per_face", " (bin letters A-Z)"); !s)
    return s;
  if (auto s = check_range(p.middle_cross_aisles, 0, p.bays_per_side - 1, "middle_cross_aisles",
                           " (every shelf block needs at least one bay)");
      !s)
    return s;
  if (p.fiducial_offset_m >= p.aisle_width_m / 2)
    return Error{fmt::format(
        "layout.generate.fiducial_offset: expected less than half the aisle width ({}), got {}",
        p.aisle_width_m / 2, p.fiducial_offset_m)};
  if (auto s = check_range(p.induction_stations, 0, 300, "induction_stations"); !s) return s;
  if (auto s = check_range(p.packing_stations, 0, 300, "packing_stations"); !s) return s;
  if (auto s = check_range(p.chargers, 0, 300, "chargers"); !s) return s;
  return {};
}

}  // namespace

Result<Warehouse> generate_layout(const LayoutParams& p) {
  if (auto s = check_params(p); !s) return s.error();
  const int n_aisles = p.aisles;
  const int bays = p.bays_per_side;
  const double a = p.aisle_width_m, d = p.shelf_depth_m, bw = p.bay_width_m;

  Warehouse w;
  w.name = p.name;
  const double width = n_aisles * a + 2.0 * n_aisles * d;
  const double run_start = p.station_zone_depth_m + p.front_cross_aisle_m;

  // Shelf blocks along y: middle cross aisles cut every run into blocks of
  // near-equal length, the first blocks taking the extra bays.
  const int blocks = p.middle_cross_aisles + 1;
  std::vector<int> block_first(blocks), block_len(blocks);
  std::vector<double> block_y(blocks);
  for (int b = 0, first = 0; b < blocks; ++b) {
    block_len[b] = bays / blocks + (b < bays % blocks ? 1 : 0);
    block_first[b] = first;
    block_y[b] = run_start + first * bw + b * p.middle_cross_aisle_m;
    first += block_len[b];
  }
  const double run_end = run_start + bays * bw + p.middle_cross_aisles * p.middle_cross_aisle_m;
  const double height = run_end + p.back_cross_aisle_m;
  w.bounds = Rect{0, 0, width, height};

  const auto aisle_min_x = [&](int aisle) { return d + (aisle - 1) * (a + 2 * d); };
  const auto bay_centre_y = [&](int j) {  // j: 0-based position along the side
    int b = 0;
    while (b + 1 < blocks && j >= block_first[b + 1]) ++b;
    return block_y[b] + (j - block_first[b]) * bw + bw / 2;
  };

  // Shelf columns left to right, each split into its blocks front to back.
  for (int col = 0; col <= n_aisles; ++col) {
    double x0 = 0, x1 = d;
    if (col > 0) {
      x0 = aisle_min_x(col) + a;
      x1 = x0 + (col == n_aisles ? d : 2 * d);
    }
    for (int b = 0; b < blocks; ++b)
      w.shelves.push_back(Rect{x0, block_y[b], x1, block_y[b] + block_len[b] * bw});
  }
  for (int i = 1; i <= n_aisles; ++i)
    w.aisles.push_back(Aisle{i, Rect{aisle_min_x(i), run_start, aisle_min_x(i) + a, run_end}});

  // Stations and their fiducials (ids 1, 2, ...).
  const double centre_y = p.station_zone_depth_m / 2;
  struct Planned {
    StationKind kind;
    Point2 at;
  };
  std::vector<Planned> planned;
  const auto plan = [&](StationKind kind, int count, Point2 first, double spacing) {
    for (int k = 0; k < count; ++k) planned.push_back({kind, {first.x + k * spacing, first.y}});
  };
  plan(StationKind::kInduction, p.induction_stations,
       p.induction_at.value_or(Point2{width / 3, centre_y}), p.station_spacing_m);
  plan(StationKind::kPacking, p.packing_stations,
       p.packing_at.value_or(Point2{2 * width / 3, centre_y}), p.station_spacing_m);
  plan(StationKind::kCharging, p.chargers,
       p.charging_at.value_or(
           Point2{width - 1.0 - (p.chargers - 1) * p.charger_spacing_m, centre_y}),
       p.charger_spacing_m);
  if (p.station_desks) {
    for (const Planned& s : planned)
      if (s.kind != StationKind::kCharging)
        w.obstacles.push_back(Rect{s.at.x - 1.5, 0.5, s.at.x + 1.5, 2.0});
  }
  int counter[3] = {0, 0, 0};
  uint32_t next_station_fiducial = 1;
  for (const Planned& s : planned) {
    const std::string name =
        fmt::format("{}-{}", to_string(s.kind), ++counter[static_cast<int>(s.kind)]);
    if (!w.bounds.contains_strictly(s.at))
      return Error{
          fmt::format("layout.generate: station {} at ({}, {}) is outside the site "
                      "({} x {} m); move it or use fewer stations",
                      name, s.at.x, s.at.y, width, height)};
    for (const auto* list : {&w.shelves, &w.obstacles}) {
      for (const Rect& r : *list)
        if (r.contains(s.at))
          return Error{
              fmt::format("layout.generate: station {} at ({}, {}) is inside a shelf "
                          "or station desk [{}, {}, {}, {}]",
                          name, s.at.x, s.at.y, r.min_x, r.min_y, r.max_x, r.max_y)};
    }
    const FiducialId fid{next_station_fiducial++};
    // Stations face the front wall, where the desk or charging contacts are.
    if (auto st = w.fiducials.add(
            Fiducial{fid, Pose::from_xy_yaw(s.at.x, s.at.y, -std::numbers::pi / 2)});
        !st)
      return st.error();
    w.stations.push_back(Station{name, s.kind, fid});
  }

  // Face fiducials and bins, aisle by aisle, left side then right side.
  const double left_yaw = std::numbers::pi;  // facing the shelf at lower x
  for (int i = 1; i <= n_aisles; ++i) {
    const double x0 = aisle_min_x(i);
    for (int side = 0; side < 2; ++side) {
      const double x = side == 0 ? x0 + p.fiducial_offset_m : x0 + a - p.fiducial_offset_m;
      const double yaw = side == 0 ? left_yaw : 0.0;
      for (int j = 0; j < bays; ++j) {
        const int bay = side * bays + j + 1;
        const FiducialId fid{static_cast<uint32_t>(i * 1000 + bay)};
        if (auto st = w.fiducials.add(Fiducial{fid, Pose::from_xy_yaw(x, bay_centre_y(j), yaw)});
            !st)
          return st.error();
        for (int k = 0; k < p.bins_per_face; ++k) {
          if (auto st = w.bins.add(BinLocation{BinCode{i, bay, static_cast<char>('A' + k)}, fid});
              !st)
            return st.error();
        }
      }
    }
  }
  return w;
}

// ----------------------------------------------------------------- slotting

std::string_view to_string(PopularityModel model) {
  return model == PopularityModel::kZipf ? "zipf" : "abc";
}

Result<PopularityModel> parse_popularity_model(std::string_view text) {
  if (text == "zipf") return PopularityModel::kZipf;
  if (text == "abc") return PopularityModel::kAbc;
  return Error{fmt::format("expected one of zipf, abc, got '{}'", text)};
}

namespace {

Result<std::vector<double>> popularity_weights(const SlottingParams& p, size_t n) {
  std::vector<double> w(n);
  if (p.popularity == PopularityModel::kZipf) {
    if (!(p.zipf_exponent >= 0) || !std::isfinite(p.zipf_exponent))
      return Error{fmt::format("layout.slotting.zipf_exponent: expected a number >= 0, got {}",
                               p.zipf_exponent)};
    for (size_t r = 0; r < n; ++r) w[r] = std::pow(static_cast<double>(r + 1), -p.zipf_exponent);
  } else {
    if (p.abc_classes.empty())
      return Error{"layout.slotting.abc_classes: expected at least one class"};
    double sku_sum = 0, demand_sum = 0;
    for (size_t c = 0; c < p.abc_classes.size(); ++c) {
      const AbcClass& k = p.abc_classes[c];
      if (!(k.sku_share > 0) || !(k.demand_share >= 0))
        return Error{
            fmt::format("layout.slotting.abc_classes[{}]: expected sku_share > 0 and "
                        "demand_share >= 0, got {} and {}",
                        c, k.sku_share, k.demand_share)};
      sku_sum += k.sku_share;
      demand_sum += k.demand_share;
    }
    if (std::abs(sku_sum - 1) > 1e-6 || std::abs(demand_sum - 1) > 1e-6)
      return Error{
          fmt::format("layout.slotting.abc_classes: sku_share and demand_share must "
                      "each sum to 1, got {} and {}",
                      sku_sum, demand_sum)};
    // Class c takes the next round(share * n) ranks; the last takes the rest.
    size_t first = 0;
    for (size_t c = 0; c < p.abc_classes.size() && first < n; ++c) {
      size_t count =
          c + 1 == p.abc_classes.size()
              ? n - first
              : std::min(n - first,
                         static_cast<size_t>(std::llround(p.abc_classes[c].sku_share * n)));
      for (size_t r = first; r < first + count; ++r)
        w[r] = p.abc_classes[c].demand_share / static_cast<double>(count);
      first += count;
    }
  }
  const double total = std::accumulate(w.begin(), w.end(), 0.0);
  if (total > 0)
    for (double& x : w) x /= total;
  return w;
}

}  // namespace

Status generate_slotting(Warehouse& w, const SlottingParams& p) {
  const size_t bins = w.bins.size();
  const size_t n = p.sku_count.value_or(std::max<size_t>(1, bins * 8 / 10));
  if (bins == 0) return Error{"slotting: the bin table is empty"};
  if (n == 0) return Error{"layout.slotting.sku_count: expected at least 1"};
  if (n > bins)
    return Error{fmt::format(
        "layout.slotting.sku_count: {} SKUs do not fit {} bins (one SKU per bin)", n, bins)};
  if (p.min_quantity < 1 || p.max_quantity < p.min_quantity)
    return Error{
        fmt::format("layout.slotting.min_quantity, max_quantity: expected 1 <= min <= "
                    "max, got {} and {}",
                    p.min_quantity, p.max_quantity)};
  auto weights = popularity_weights(p, n);
  if (!weights) return weights.error();

  // order[k] = index of the bin that receives the k-th most popular SKU.
  std::vector<size_t> order(bins);
  std::iota(order.begin(), order.end(), size_t{0});
  if (p.fast_movers_near_front) {
    std::vector<Point2> targets;
    for (const Station* s : w.stations_of(StationKind::kPacking)) {
      auto pose = w.fiducials.pose(s->fiducial);
      if (!pose)
        return Error{fmt::format("slotting: station '{}': {}", s->name, pose.error().message)};
      targets.push_back(pose->position2d());
    }
    if (targets.empty())
      return Error{"slotting: fast_movers_near_front needs a packing station, the layout has none"};
    std::vector<double> dist(bins);
    for (size_t i = 0; i < bins; ++i) {
      auto pose = w.fiducials.pose(w.bins.all()[i].fiducial);
      if (!pose)
        return Error{fmt::format("slotting: bin '{}': {}", w.bins.all()[i].code.str(),
                                 pose.error().message)};
      double best = INFINITY;
      for (Point2 t : targets) best = std::min(best, distance_squared(pose->position2d(), t));
      dist[i] = best;
    }
    // Ties (bins of one face, mirrored faces) keep bin-table order.
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t x, size_t y) { return dist[x] < dist[y]; });
  } else {
    Rng rng(p.seed, StreamKind::kSlotting, 0);
    for (size_t i = bins - 1; i > 0; --i) {
      const auto j = static_cast<size_t>(rng.uniform_int(0, static_cast<int64_t>(i)));
      std::swap(order[i], order[j]);
    }
  }

  Slotting slotting;
  for (size_t r = 0; r < n; ++r) {
    Rng rng(p.seed, StreamKind::kSlotting, r + 1);
    const std::string sku = fmt::format("SKU{:06}", r + 1);
    if (auto s = slotting.add(SlotEntry{sku, w.bins.all()[order[r]].code.str(),
                                        rng.uniform_int(p.min_quantity, p.max_quantity)});
        !s)
      return s;
    if (auto s = slotting.set_popularity(sku, (*weights)[r]); !s) return s;
  }
  w.slotting = std::move(slotting);
  return {};
}

Result<Warehouse> default_warehouse() {
  auto w = generate_layout(LayoutParams{});
  if (!w) return w;
  if (auto s = generate_slotting(*w, SlottingParams{}); !s) return s.error();
  return w;
}

}  // namespace fleetpick
