#include "scenario_warnings.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <set>

#include "fleetpick/controller/controller.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/orders/stream.h"

namespace fleetpick::cli {

std::optional<std::string> orders_outside_shift_warning(const sim::Scenario& scenario) {
  if (scenario.orders.source != sim::OrderSource::kCsv || scenario.orders.csv.empty())
    return std::nullopt;
  auto table = read_csv_file(scenario.orders.csv);
  if (!table || table->rows.empty()) return std::nullopt;
  const auto release_column = table->find_column("release_s");
  const auto id_column = table->find_column("order_id");
  if (!release_column || !id_column) return std::nullopt;
  // An order's release is its first row's (the loader refuses rows of one
  // order that disagree).
  std::map<std::string, double> release_of;
  for (const CsvRow& row : table->rows) {
    auto release = table->number(row, *release_column);
    // A bad value is the loader's error to report.
    if (!release || !(*release >= 0 && *release <= kMaxOrderTimeS)) return std::nullopt;
    release_of.emplace(table->text(row, *id_column), *release);
  }
  double first = std::numeric_limits<double>::infinity(), last = 0;
  size_t after = 0;
  for (const auto& [id, release] : release_of) {
    first = std::min(first, release);
    last = std::max(last, release);
    // The simulator takes the orders with release < shift (sim/world.cpp).
    if (from_seconds(release) >= scenario.shift) ++after;
  }
  if (after == 0) return std::nullopt;
  if (after == release_of.size())
    return fmt::format(
        "warning: orders.csv {}: no order is released within the shift ({}): the first release "
        "is at {} (release_s {}); the run has no orders (lengthen shift, or check release_s)",
        scenario.orders.csv, sim::format_duration(scenario.shift),
        sim::format_duration(from_seconds(first)), first);
  return fmt::format(
      "warning: orders.csv {}: {} of its {} orders {} released after the shift ({}) and {} left "
      "out: the last release is at {} (release_s {}); lengthen shift, or check release_s (seconds)",
      scenario.orders.csv, after, release_of.size(), after == 1 ? "is" : "are",
      sim::format_duration(scenario.shift), after == 1 ? "is" : "are",
      sim::format_duration(from_seconds(last)), last);
}

std::optional<std::string> zones_without_pickers_warning(const sim::Scenario& scenario) {
  const int zones = scenario.pickers.zones, pickers = scenario.pickers.count;
  if (scenario.pickers.awareness != controller::PickerAwareness::kZone || zones <= pickers)
    return std::nullopt;
  const std::string unpicked = pickers + 1 == zones
                                   ? fmt::format("zone {} has", pickers)
                                   : fmt::format("zones {} to {} have", pickers, zones - 1);
  return fmt::format(
      "warning: pickers.zones {} with pickers.count {} (awareness: zone): {} no picker (picker p "
      "picks in zone p mod {}), so a robot with an item there waits until the shift ends; expected "
      "pickers.zones <= pickers.count",
      zones, pickers, unpicked, zones);
}

std::optional<std::string> zones_without_aisles_warning(const sim::Scenario& scenario) {
  const int zones = scenario.pickers.zones, aisles = scenario.layout.generate.aisles;
  if (scenario.pickers.awareness != controller::PickerAwareness::kZone ||
      scenario.layout.source != LayoutSource::kGenerate || zones <= aisles)
    return std::nullopt;
  const std::vector<int> empty = controller::zones_without_aisles(aisles, zones);
  std::string list;
  for (size_t i = 0; i < empty.size() && i < 8; ++i)
    list += fmt::format("{}{}", i ? ", " : "", empty[i]);
  if (empty.size() > 8) list += fmt::format(" and {} more", empty.size() - 8);
  return fmt::format(
      "warning: pickers.zones {} with layout.generate.aisles {} (awareness: zone): zone{} {} "
      "hold{} no aisle, so the pickers working {} (picker p works zone p mod {}) never pick; "
      "expected pickers.zones <= {}",
      zones, aisles, empty.size() == 1 ? "" : "s", list, empty.size() == 1 ? "s" : "",
      empty.size() == 1 ? "it" : "them", zones, aisles);
}

std::optional<std::string> aisle_lanes_on_an_edge_warning(const sim::Scenario& scenario) {
  if (scenario.traffic.model != sim::TrafficModel::kZones ||
      scenario.layout.source != LayoutSource::kGenerate)
    return std::nullopt;
  const double width = scenario.layout.generate.aisle_width_m;
  const double lane = scenario.traffic.lane_width_m;
  if (!(lane > 0)) return std::nullopt;
  // As sim/world.cpp counts them.
  const auto lanes_of = [&](double w) {
    return std::max(1, static_cast<int>(std::floor(w / lane + 1e-9)));
  };
  const int lanes = lanes_of(width);
  const auto to_mm = [](double m) { return std::round(m * 1000) / 1000 + 0.0; };
  const double edge = kLaneEdgeShare * lane;
  const auto what = [](int n) {
    return n == 1 ? std::string("1 lane: one robot at a time, and a dwelling robot blocks it")
                  : fmt::format("{} lanes: robots pass a dwelling one", n);
  };
  const double wider = (lanes + 1) * lane;  // the width of one lane more
  if (wider - width <= edge + 1e-9)
    return fmt::format(
        "warning: traffic: layout.generate.aisle_width {:g} m is {:g} m short of {} lanes of "
        "traffic.lane_width {:g} m; it holds {} ({:g} m would hold {}). Throughput changes by a "
        "lot across this edge: measure the real aisles, or sweep both widths",
        width, to_mm(wider - width), lanes + 1, lane, what(lanes), wider, what(lanes + 1));
  const double narrower = lanes * lane;  // below it, one lane fewer
  if (lanes >= 2 && width - narrower <= edge + 1e-9)
    return fmt::format(
        "warning: traffic: layout.generate.aisle_width {:g} m holds {} lanes of "
        "traffic.lane_width {:g} m with {:g} m to spare ({}); below {:g} m it would hold {}. "
        "Throughput changes by a lot across this edge: measure the real aisles, or sweep both "
        "widths",
        width, lanes, lane, to_mm(width - narrower), what(lanes), narrower, what(lanes - 1));
  return std::nullopt;
}

void warn_about_scenario(const sim::Scenario& scenario) {
  static std::mutex mu;
  static std::set<std::string> printed;
  for (const auto& warning :
       {orders_outside_shift_warning(scenario), zones_without_pickers_warning(scenario),
        zones_without_aisles_warning(scenario), aisle_lanes_on_an_edge_warning(scenario)}) {
    if (!warning) continue;
    std::lock_guard lock(mu);
    if (printed.insert(*warning).second) std::cerr << *warning << "\n";
  }
}

}  // namespace fleetpick::cli
