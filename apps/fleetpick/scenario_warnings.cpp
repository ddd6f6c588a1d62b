#include "scenario_warnings.h"

#include <fmt/format.h>

#include <iostream>
#include <limits>
#include <mutex>
#include <set>

#include "fleetpick/core/csv.h"
#include "fleetpick/orders/stream.h"

namespace fleetpick::cli {

std::optional<std::string> orders_outside_shift_warning(const sim::Scenario& scenario) {
  if (scenario.orders.source != sim::OrderSource::kCsv || scenario.orders.csv.empty())
    return std::nullopt;
  auto table = read_csv_file(scenario.orders.csv);
  if (!table || table->rows.empty()) return std::nullopt;
  const auto column = table->find_column("release_s");
  if (!column) return std::nullopt;
  double first = std::numeric_limits<double>::infinity();
  for (const CsvRow& row : table->rows) {
    auto release = table->number(row, *column);
    // A bad value is the loader's error to report.
    if (!release || !(*release >= 0 && *release <= kMaxOrderTimeS)) return std::nullopt;
    first = std::min(first, *release);
  }
  // The simulator takes the orders with release < shift (sim/world.cpp).
  if (from_seconds(first) < scenario.shift) return std::nullopt;
  return fmt::format(
      "warning: orders.csv {}: no order is released within the shift ({}): the first release is "
      "at {} (release_s {}); the run has no orders (lengthen shift, or check release_s)",
      scenario.orders.csv, sim::format_duration(scenario.shift),
      sim::format_duration(from_seconds(first)), first);
}

void warn_about_scenario(const sim::Scenario& scenario) {
  static std::mutex mu;
  static std::set<std::string> printed;
  const auto warning = orders_outside_shift_warning(scenario);
  if (!warning) return;
  std::lock_guard lock(mu);
  if (printed.insert(*warning).second) std::cerr << *warning << "\n";
}

}  // namespace fleetpick::cli
