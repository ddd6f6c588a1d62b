#include "fleetpick/sim/metrics.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "fleetpick/core/sort.h"
#include "fleetpick/sim/output.h"

namespace fleetpick::sim {

Summary summarize(std::vector<double> v) {
  Summary s;
  s.count = v.size();
  if (v.empty()) return s;
  sort_ascending(v);  // core/sort.h: std::sort's order in linear time
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  auto rank = [&](double q) {
    // Nearest rank: the smallest value with at least q of the sample at or below.
    size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
    k = std::clamp<size_t>(k, 1, v.size());
    return v[k - 1];
  };
  s.p50 = rank(0.50);
  s.p90 = rank(0.90);
  s.p95 = rank(0.95);
  s.p99 = rank(0.99);
  s.max = v.back();
  return s;
}

const std::vector<KpiDef>& kpi_definitions() {
  static const std::vector<KpiDef> defs = {
      {"units_per_hour", "Units per hour", "units/h", true},
      {"units_per_picker_hour", "Units per picker-hour", "units/picker-h", true},
      {"lines_per_hour", "Lines per hour", "lines/h", true},
      {"orders_per_hour", "Orders per hour", "orders/h", true},
      {"dwell_mean_s", "Mean dwell", "s", false, "visits"},
      {"dwell_p50_s", "Dwell p50", "s", false, "visits"},
      {"dwell_p90_s", "Dwell p90", "s", false, "visits"},
      {"dwell_p95_s", "Dwell p95", "s", false, "visits"},
      {"dwell_p99_s", "Dwell p99", "s", false, "visits"},
      {"dwell_max_s", "Dwell max", "s", false, "visits"},
      {"dwell_total_h", "Total robot dwell", "robot-h", false},
      {"dwell_h_per_1000_units", "Robot dwell per 1,000 units", "robot-h", false, "units"},
      {"skips", "Skips", "visits", false},
      {"returns", "Return visits", "visits", false},
      {"skipped_twice", "Items skipped twice", "items", false},
      {"return_dwell_mean_s", "Mean dwell on return visits", "s", false, "returns"},
      {"robot_utilisation", "Robot utilisation", "share", true, "", false},
      {"picker_utilisation", "Picker utilisation", "share", true},
      {"order_cycle_mean_s", "Order cycle time, mean", "s", false, "orders_completed"},
      {"order_cycle_p95_s", "Order cycle time, p95", "s", false, "orders_completed"},
      {"visits", "Visits", "visits", true, "", false},
      {"units", "Units picked", "units", true},
      {"lines", "Lines picked", "lines", true},
      {"orders_completed", "Orders completed", "orders", true},
      {"orders_released", "Orders released", "orders", true},
      {"orders_open", "Orders open at end", "orders", false},
      {"orders_late", "Orders late (packed after due, or open past due)", "orders", false},
      {"picker_distance_km", "Picker distance walked", "km", false},
      {"robot_distance_km", "Robot distance driven", "km", false},
      {"orders_waiting", "Orders waiting for a robot at end", "orders", false},
      {"keeps_up", "Keeps up with demand (share of runs)", "share", true},
      {"charger_load", "Charger load (> 1: the chargers cannot keep the fleet charged)", "share",
       false},
  };
  return defs;
}

bool measured(const Kpis& kpis, size_t kpi) {
  const auto& defs = kpi_definitions();
  if (kpi >= defs.size() || defs[kpi].sample.empty()) return true;
  const size_t sample = kpi_index(defs[kpi].sample);
  return sample < kpis.values.size() && kpis.values[sample] > 0;
}

size_t kpi_index(const std::string& key) {
  const auto& defs = kpi_definitions();
  for (size_t i = 0; i < defs.size(); ++i)
    if (defs[i].key == key) return i;
  throw std::out_of_range("kpi_index: no KPI has the key '" + key + "'");
}

std::optional<double> Kpis::find(const std::string& key) const {
  const auto& defs = kpi_definitions();
  for (size_t i = 0; i < defs.size() && i < values.size(); ++i)
    if (defs[i].key == key) return values[i];
  return std::nullopt;
}

double Kpis::get(const std::string& key) const {
  if (const std::optional<double> v = find(key)) return *v;
  throw std::out_of_range("Kpis::get: no KPI has the key '" + key + "'");
}

RunStats run_stats(const SimResult& r) {
  if (r.stats) return *r.stats;
  RunStats stats(r.warm_up);
  for (const auto& v : r.visits) stats.add(v);
  for (const auto& o : r.orders) stats.add(o);
  return stats;
}

std::vector<double> visit_dwells_s(const SimResult& r, bool served_only) {
  return r.stats ? r.stats->dwells_s(served_only) : run_stats(r).dwells_s(served_only);
}

std::vector<double> order_cycle_times_s(const SimResult& r) {
  return r.stats ? r.stats->cycle_times_s() : run_stats(r).cycle_times_s();
}

int64_t orders_open_at_warm_up(const SimResult& r) {
  return r.stats ? r.stats->orders_open_at_warm_up : run_stats(r).orders_open_at_warm_up;
}

bool keeps_up(const SimResult& r) {
  return r.saturation || r.orders_waiting_at_end <= r.fleet_order_capacity;
}

double charger_load(const SimResult& r) {
  const std::optional<EnergyBalance> balance = energy_balance(r);
  return balance ? balance->charger_load() : 0.0;
}

namespace {
int64_t at_state(const std::vector<int64_t>& snapshot, size_t state) {
  return state < snapshot.size() ? snapshot[state] : 0;
}
double share_of(const std::vector<int64_t>& state_ms, size_t state, int count, Millis window) {
  const double total = static_cast<double>(count) * static_cast<double>(window.count());
  return total > 0 && state < state_ms.size() ? static_cast<double>(state_ms[state]) / total : 0.0;
}
}  // namespace

double WindowTimes::robot_share(size_t state, int robots) const {
  return share_of(robot_state_ms, state, robots, window);
}
double WindowTimes::picker_share(size_t state, int pickers) const {
  return share_of(picker_state_ms, state, pickers, window);
}

WindowTimes window_times(const SimResult& r) {
  const CounterSnapshot& at = r.at_warm_up;
  WindowTimes w;
  w.window = std::max(Millis{0}, r.horizon - r.warm_up);
  w.robot_state_ms = r.robot_state_ms;
  for (size_t s = 0; s < w.robot_state_ms.size(); ++s)
    w.robot_state_ms[s] -= at_state(at.robot_state_ms, s);
  w.picker_state_ms = r.picker_state_ms;
  for (size_t s = 0; s < w.picker_state_ms.size(); ++s)
    w.picker_state_ms[s] -= at_state(at.picker_state_ms, s);
  w.picker_distance_m = r.picker_distance_m - at.picker_distance_m;
  w.robot_distance_m = r.robot_distance_m - at.robot_distance_m;
  return w;
}

TrafficBooks window_traffic(const SimResult& r) {
  TrafficBooks w = r.traffic;
  const TrafficBooks& at = r.at_warm_up.traffic;
  if (!w.on() || !at.on()) return w;
  const auto subtract = [](std::vector<int64_t>& from, const std::vector<int64_t>& before) {
    for (size_t i = 0; i < from.size() && i < before.size(); ++i) from[i] -= before[i];
  };
  subtract(w.robot_blocked_ms, at.robot_blocked_ms);
  subtract(w.aisle_blocked_ms, at.aisle_blocked_ms);
  subtract(w.aisle_blocks, at.aisle_blocks);
  subtract(w.aisle_entries, at.aisle_entries);
  w.blocks -= at.blocks;
  w.max_wait_ms = w.max_wait_ms_in_window;
  return w;
}

int64_t blocked_ms(const TrafficBooks& traffic) {
  int64_t sum = 0;
  for (int64_t ms : traffic.robot_blocked_ms) sum += ms;
  return sum;
}

Kpis compute_kpis(const SimResult& r) {
  // The window [warm_up, horizon): visits by when their dwell ended, orders
  // by when they were packed (released: by release), running totals less
  // their value at warm_up. With no warm-up every record and total counts.
  const WindowTimes times = window_times(r);
  const Millis window = times.window;
  const CounterSnapshot& at = r.at_warm_up;
  const int64_t units_picked = r.units_picked - at.units_picked;
  const int64_t lines_picked = r.lines_picked - at.lines_picked;
  const double hours = to_seconds(window) / 3600.0;
  std::optional<RunStats> from_records;
  const RunStats& stats = r.stats ? *r.stats : from_records.emplace(run_stats(r));
  const Summary dwell = summarize(stats.dwells_s(false));
  const Summary cycle = summarize(stats.cycle_times_s());
  const int64_t skips = stats.skips, returns = stats.returns, twice = stats.skipped_twice;
  const int64_t completed = stats.orders_completed, visits = stats.visits;
  const double return_dwell = stats.return_dwell_s, dwell_total_s = stats.dwell_total_s;
  const int64_t late = stats.orders_late(r.horizon), released = stats.orders_released;
  const int64_t open = stats.orders_open;
  const double robot_time = static_cast<double>(r.robots) * static_cast<double>(window.count());
  const double picker_time = static_cast<double>(r.pickers) * static_cast<double>(window.count());
  const auto idle_robot = static_cast<size_t>(RobotState::kIdle);
  const auto idle_picker = static_cast<size_t>(PickerState::kIdle);
  const double robot_idle = static_cast<double>(times.robot_state_ms[idle_robot]);
  // Utilisation of the robots' time in service: a robot out of service is
  // neither busy nor available.
  const double robot_in_service =
      robot_time -
      static_cast<double>(times.robot_state_ms[static_cast<size_t>(RobotState::kOutOfService)]);
  const double picker_idle = static_cast<double>(times.picker_state_ms[idle_picker]);
  const double per_hour = hours > 0 ? 1.0 / hours : 0.0;
  Kpis k;
  k.values = {
      static_cast<double>(units_picked) * per_hour,
      r.pickers > 0 ? static_cast<double>(units_picked) * per_hour / r.pickers : 0.0,
      static_cast<double>(lines_picked) * per_hour,
      static_cast<double>(completed) * per_hour,
      dwell.mean,
      dwell.p50,
      dwell.p90,
      dwell.p95,
      dwell.p99,
      dwell.max,
      dwell_total_s / 3600.0,
      units_picked > 0 ? dwell_total_s / 3600.0 / (static_cast<double>(units_picked) / 1000.0)
                       : 0.0,
      static_cast<double>(skips),
      static_cast<double>(returns),
      static_cast<double>(twice),
      returns > 0 ? return_dwell / static_cast<double>(returns) : 0.0,
      robot_in_service > 0 ? 1.0 - robot_idle / robot_in_service : 0.0,
      picker_time > 0 ? 1.0 - picker_idle / picker_time : 0.0,
      cycle.mean,
      cycle.p95,
      static_cast<double>(visits),
      static_cast<double>(units_picked),
      static_cast<double>(lines_picked),
      static_cast<double>(completed),
      static_cast<double>(released),
      static_cast<double>(open),
      static_cast<double>(late),
      times.picker_distance_m / 1000.0,
      times.robot_distance_m / 1000.0,
      static_cast<double>(r.orders_waiting_at_end),
      keeps_up(r) ? 1.0 : 0.0,
      charger_load(r),
  };
  return k;
}

}  // namespace fleetpick::sim
