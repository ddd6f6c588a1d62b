// The warm-up (`warm_up`, docs/model.md "Warm-up"): every KPI is measured
// over [warm_up, end). With a warm-up the KPIs equal what the run's own
// visit and order records and time series give over that window, computed
// here independently of the world's counter snapshot; the run itself does not
// change; a world stepped at any times (the live server's way) gives the same
// KPIs; the station, staff, charging and traffic figures are the window's
// too; and the key is checked at load time. (warm_up 0 leaving every output
// as it was is the golden tests' job: tests/sim/golden_test.cpp.)
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "fleetpick/core/rng.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/sim/world.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

using ::testing::HasSubstr;

constexpr Millis kWarmUp{30 * 60'000};  // two 15 min time-series bins

Scenario warm_scenario() {
  Scenario s = simtest::small_scenario();  // 2 h
  s.orders.stream.due_after = Millis{6 * 60'000};
  s.warm_up = kWarmUp;
  return s;
}

double nearest_rank(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::clamp<size_t>(k, 1, v.size()) - 1];
}

TEST(WarmUp, KpisAreThoseOfTheWindowsRecords) {
  const Scenario s = warm_scenario();
  const simtest::SimRun run = simtest::run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  ASSERT_EQ(r.warm_up, kWarmUp);
  const Kpis k = compute_kpis(r);
  const Millis end = r.horizon;
  const double hours = to_seconds(end - kWarmUp) / 3600.0;

  // Units and lines: served visits whose service ended in the window.
  int64_t units = 0, lines = 0, visits = 0, skips = 0;
  std::vector<double> dwells;
  for (const VisitRecord& v : r.visits) {
    if (v.served && v.service_end >= kWarmUp && v.service_end < end) {
      units += v.units;
      lines += v.lines;
    }
    if (v.dwell_end < kWarmUp) continue;
    ++visits;
    skips += !v.served;
    dwells.push_back(to_seconds(v.dwell()));
  }
  int64_t units_all = 0;
  for (const VisitRecord& v : r.visits)
    if (v.served && v.service_end < end) units_all += v.units;
  ASSERT_GT(units, 0);
  ASSERT_LT(units, units_all) << "the warm-up left some units out";
  EXPECT_EQ(k.get("units"), static_cast<double>(units));
  EXPECT_EQ(k.get("lines"), static_cast<double>(lines));
  EXPECT_NEAR(k.get("units_per_hour"), static_cast<double>(units) / hours, 1e-9);
  EXPECT_NEAR(k.get("units_per_picker_hour"), static_cast<double>(units) / hours / s.pickers.count,
              1e-9);
  EXPECT_EQ(k.get("visits"), static_cast<double>(visits));
  EXPECT_EQ(k.get("skips"), static_cast<double>(skips));
  double dwell_sum = 0;
  for (double d : dwells) dwell_sum += d;
  EXPECT_NEAR(k.get("dwell_mean_s"), dwell_sum / static_cast<double>(dwells.size()), 1e-9);
  EXPECT_EQ(k.get("dwell_p95_s"), nearest_rank(dwells, 0.95));
  EXPECT_NEAR(k.get("dwell_total_h"), dwell_sum / 3600.0, 1e-9);

  // Orders: packed in the window (cycle times too), released in it, late.
  int64_t completed = 0, released = 0, late = 0, open = 0;
  std::vector<double> cycles;
  for (const OrderRecord& o : r.orders) {
    if (o.release >= kWarmUp) ++released;
    if (!o.packed) ++open;
    if (o.packed && *o.packed >= kWarmUp) {
      ++completed;
      cycles.push_back(to_seconds(*o.packed - o.release));
      late += *o.packed > o.due;
    } else if (!o.packed) {
      late += end > o.due;
    }
  }
  ASSERT_GT(completed, 0);
  EXPECT_EQ(k.get("orders_completed"), static_cast<double>(completed));
  EXPECT_NEAR(k.get("orders_per_hour"), static_cast<double>(completed) / hours, 1e-9);
  EXPECT_EQ(k.get("orders_released"), static_cast<double>(released));
  EXPECT_EQ(k.get("orders_open"), static_cast<double>(open));
  EXPECT_EQ(k.get("orders_late"), static_cast<double>(late));
  EXPECT_EQ(k.get("order_cycle_p95_s"), nearest_rank(cycles, 0.95));

  // State times: the time-series bins from the warm-up on (it falls on a
  // bin edge here), which the world books apart from its snapshot.
  const auto first_bin = static_cast<size_t>(kWarmUp / r.series.interval);
  auto share_from = [&](const std::vector<std::vector<int64_t>>& bins, size_t idle, int count) {
    int64_t idle_ms = 0;
    for (size_t b = first_bin; b < bins[idle].size(); ++b) idle_ms += bins[idle][b];
    return 1.0 - static_cast<double>(idle_ms) /
                     (static_cast<double>(count) * static_cast<double>((end - kWarmUp).count()));
  };
  EXPECT_NEAR(
      k.get("robot_utilisation"),
      share_from(r.series.robot_state_ms, static_cast<size_t>(RobotState::kIdle), s.robots.count),
      1e-12);
  EXPECT_NEAR(k.get("picker_utilisation"),
              share_from(r.series.picker_state_ms, static_cast<size_t>(PickerState::kIdle),
                         s.pickers.count),
              1e-12);
}

// summary.json's robot_time and picker_time, its Little's L and the text
// summary's "Robot time" and "Picker time" lines are the window's, as the
// KPIs: the state shares from the time-series bins from the warm-up on
// (booked apart from the world's snapshot), the distance the KPI's, L from
// the order records. They used to be the whole run's under a warm-up.
TEST(WarmUp, TheFleetsTimeAndDistanceAreThoseOfTheWindow) {
  const Scenario s = warm_scenario();
  const simtest::SimRun run = simtest::run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  const Kpis k = compute_kpis(r);
  const auto j = summary_json(s, r, k);
  const Millis end = r.horizon;
  const auto first_bin = static_cast<size_t>(kWarmUp / r.series.interval);
  const auto window_share = [&](const std::vector<std::vector<int64_t>>& bins, size_t state,
                                int count) {
    int64_t ms = 0;
    for (size_t b = first_bin; b < bins[state].size(); ++b) ms += bins[state][b];
    return static_cast<double>(ms) /
           (static_cast<double>(count) * static_cast<double>((end - kWarmUp).count()));
  };
  const auto whole_share = [&](const std::vector<int64_t>& totals, size_t state, int count) {
    return static_cast<double>(totals[state]) /
           (static_cast<double>(count) * static_cast<double>(end.count()));
  };
  // Each share against the window's bins; how many differ from the whole run's.
  const auto check = [&](const char* key, const std::vector<std::string>& states,
                         const std::vector<std::vector<int64_t>>& bins,
                         const std::vector<int64_t>& totals, int count) {
    int differs = 0;
    for (size_t st = 0; st < states.size(); ++st) {
      SCOPED_TRACE(states[st]);
      const double got = j[key][states[st]].get<double>();
      EXPECT_NEAR(got, window_share(bins, st, count), 1e-12);
      differs += std::abs(got - whole_share(totals, st, count)) > 1e-6;
    }
    return differs;
  };
  // summary.json's names, in RobotState and PickerState order.
  const int differs = check("robot_time", {"driving", "dwelling", "served", "station", "idle"},
                            r.series.robot_state_ms, r.robot_state_ms, s.robots.count) +
                      check("picker_time", {"walking", "picking", "idle"}, r.series.picker_state_ms,
                            r.picker_state_ms, s.pickers.count);
  EXPECT_GT(differs, 0) << "the warm-up should change some share here";
  const double walked_m = j["picker_time"]["distance_m"].get<double>();
  EXPECT_DOUBLE_EQ(walked_m, k.get("picker_distance_km") * 1000);
  EXPECT_LT(walked_m, r.picker_distance_m) << "the pickers walked before the warm-up ended";
  // Little's L over the window: each order's time in the system within it,
  // from the order records (released until packed, or the end).
  double in_system_ms = 0;
  for (const OrderRecord& o : r.orders) {
    const Millis from = std::max(o.release, kWarmUp), to = o.packed ? *o.packed : end;
    if (to > from) in_system_ms += static_cast<double>((to - from).count());
  }
  const double window_ms = static_cast<double>((end - kWarmUp).count());
  EXPECT_NEAR(j["little"]["orders_in_system_mean"].get<double>(), in_system_ms / window_ms,
              1e-9 * in_system_ms / window_ms);
  // The text summary's lines, from the same shares.
  const std::string table = summary_table(s, r, k);
  EXPECT_THAT(table,
              HasSubstr(fmt::format("idle {:.0f}%", 100 * j["robot_time"]["idle"].get<double>())));
  EXPECT_THAT(table, HasSubstr(fmt::format("{:.1f} km walked", walked_m / 1000)));
}

// A run with a warm-up, stations, staff and charging all on; the same run
// stopped at the warm-up; the first hour (batteries low from the start,
// every robot charging) differs from the second.
struct WindowRuns {
  Scenario full, prefix;
  simtest::SimRun a, b;
};

WindowRuns station_staff_charging_runs() {
  WindowRuns w;
  Scenario& s = w.full;
  s = simtest::small_scenario();  // 2 h
  s.warm_up = Millis{3'600'000};  // four 15 min time-series bins
  s.output.event_log = true;
  s.layout.generate.induction_stations = 2;
  s.layout.generate.packing_stations = 2;
  s.induction.lanes = 1;
  s.packing.lanes = 1;
  s.induction.staff = 1;
  s.packing.staff = 1;
  s.pickers.count = 6;
  s.charging.enabled = true;
  s.layout.generate.chargers = 2;
  s.charging.initial = 30;
  s.charging.initial_spread = 20;
  s.charging.rate_per_hour = 120;
  w.prefix = s;
  w.prefix.shift = s.warm_up;
  w.prefix.warm_up = Millis{0};
  w.a = simtest::run_scenario(w.full);
  w.b = simtest::run_scenario(w.prefix);
  return w;
}

double mean_s(int64_t ms, int64_t count) {
  return count > 0 ? static_cast<double>(ms) / 1000.0 / static_cast<double>(count) : 0.0;
}

// The station, staff and charging figures of summary.json are those of the
// window: the whole run's books less those of the same run stopped at the
// warm-up, and (charging) what the time series and the event log give from
// the warm-up on.
TEST(WarmUp, StationStaffAndChargingFiguresAreThoseOfTheWindow) {
  const WindowRuns w = station_staff_charging_runs();
  ASSERT_TRUE(w.a.site && w.b.site);
  const SimResult &r = w.a.result, &first = w.b.result;
  simtest::expect_state_times_add_up(r);
  const Millis from = w.full.warm_up, end = r.horizon;
  // The run stopped at the warm-up is the run's first hour.
  ASSERT_EQ(first.lines_picked, r.at_warm_up.lines_picked);
  ASSERT_EQ(first.robot_state_ms, r.at_warm_up.robot_state_ms);
  ASSERT_EQ(first.picker_state_ms, r.at_warm_up.picker_state_ms);
  const auto j = summary_json(w.full, r, compute_kpis(r));
  const auto whole = [&] {
    Scenario s = w.full;
    s.warm_up = Millis{0};
    SimResult copy = r;
    copy.warm_up = Millis{0};
    copy.at_warm_up = CounterSnapshot{};
    if (copy.charging) copy.charging->lowest_level_in_window = copy.charging->lowest_level;
    return summary_json(s, copy, compute_kpis(copy));
  }();

  // Stations: robots served and their queue wait in the window.
  ASSERT_EQ(j["stations"].size(), r.stations.size());
  int differs = 0;
  for (size_t k = 0; k < r.stations.size(); ++k) {
    SCOPED_TRACE(r.stations[k].name);
    const int64_t served = r.stations[k].served - first.stations[k].served;
    const int64_t wait = r.stations[k].wait_ms - first.stations[k].wait_ms;
    EXPECT_EQ(j["stations"][k]["robots_served"].get<int64_t>(), served);
    EXPECT_DOUBLE_EQ(j["stations"][k]["queue_wait_mean_s"].get<double>(), mean_s(wait, served));
    differs += j["stations"][k]["queue_wait_mean_s"] != whole["stations"][k]["queue_wait_mean_s"];
  }
  EXPECT_GT(differs, 0) << "the cut should matter here";

  // Staff: their time shares over staff x window, recalls, the robots'
  // wait for staff.
  ASSERT_EQ(j["staff"].size(), r.staff.size());
  const auto window_ms = static_cast<double>((end - from).count());
  for (size_t i = 0; i < r.staff.size(); ++i) {
    const StaffStats &all = r.staff[i], &before = first.staff[i];
    SCOPED_TRACE(all.induction ? "induction" : "packing");
    const double time = static_cast<double>(all.staff) * window_ms;
    const auto state = [&](PickerState st) {
      return static_cast<double>(all.state_ms[static_cast<size_t>(st)] -
                                 before.state_ms[static_cast<size_t>(st)]) /
             time;
    };
    const auto& sj = j["staff"][i];
    EXPECT_DOUBLE_EQ(sj["serving_share"].get<double>(), state(PickerState::kStation));
    EXPECT_DOUBLE_EQ(sj["picking_share"].get<double>(), state(PickerState::kPicking));
    EXPECT_DOUBLE_EQ(sj["to_station_share"].get<double>(),
                     static_cast<double>(all.to_station_ms - before.to_station_ms) / time);
    EXPECT_EQ(sj["recalls"].get<int64_t>(), all.recalls - before.recalls);
    EXPECT_EQ(sj["robots_taken"].get<int64_t>(), all.taken - before.taken);
    EXPECT_DOUBLE_EQ(sj["staff_wait_mean_s"].get<double>(),
                     mean_s(all.staff_wait_ms - before.staff_wait_ms, all.taken - before.taken));
    EXPECT_NE(sj["serving_share"], whole["staff"][i]["serving_share"]);
  }
  // Only staff serve at a station: their serving time is the pickers'
  // station time in the time series from the warm-up on.
  const auto first_bin = static_cast<size_t>(from / r.series.interval);
  double serving = 0;
  for (const auto& sj : j["staff"])
    serving += sj["serving_share"].get<double>() * sj["staff"].get<double>() * window_ms;
  int64_t station_bins = 0;
  const auto& station_row = r.series.picker_state_ms[static_cast<size_t>(PickerState::kStation)];
  for (size_t b = first_bin; b < station_row.size(); ++b) station_bins += station_row[b];
  EXPECT_NEAR(serving, static_cast<double>(station_bins), 1e-6);

  // Charging: the charging state in the time series from the warm-up on,
  // and the charges the event log shows starting in the window.
  ASSERT_TRUE(r.charging);
  const auto& row = r.series.robot_state_ms[static_cast<size_t>(RobotState::kCharging)];
  int64_t charging_ms = 0;
  for (size_t b = first_bin; b < row.size(); ++b) charging_ms += row[b];
  int64_t charges = 0, queue_ms = 0;
  std::vector<Millis> arrived(static_cast<size_t>(r.robots), Millis{-1});
  for (const EventLogEntry& e : r.event_log) {
    if (e.robot < 0) continue;
    if (e.event == "charger_arrive") arrived[static_cast<size_t>(e.robot)] = e.at;
    if (e.event == "charge_start" && e.at >= from) {
      ++charges;
      queue_ms += (e.at - arrived[static_cast<size_t>(e.robot)]).count();
    }
  }
  const auto& cj = j["charging"];
  EXPECT_EQ(cj["charges"].get<int64_t>(), charges);
  EXPECT_DOUBLE_EQ(cj["charge_time_share"].get<double>(),
                   static_cast<double>(charging_ms) / (r.robots * window_ms));
  EXPECT_DOUBLE_EQ(cj["robots_unavailable_mean"].get<double>(),
                   static_cast<double>(charging_ms) / window_ms);
  EXPECT_DOUBLE_EQ(cj["queue_wait_mean_s"].get<double>(), mean_s(queue_ms, charges));
  EXPECT_GE(cj["lowest_level_pct"].get<double>(), whole["charging"]["lowest_level_pct"]);
  EXPECT_NE(cj["charges"], whole["charging"]["charges"]);
  EXPECT_NE(cj["charge_time_share"], whole["charging"]["charge_time_share"]);
  // The table shows the window's figures too.
  const std::string table = summary_table(w.full, r, compute_kpis(r));
  EXPECT_THAT(table, HasSubstr(fmt::format("{} charges at", charges)));
}

// traffic.model: zones with a warm-up that falls in the middle of a robot's
// wait at an aisle mouth: the traffic figures of summary.json, the text
// summary and the report are the window's, the run's books less those of
// the same run stopped at the warm-up (which books that open wait up to
// its end, as the snapshot must cut it).
TEST(WarmUp, TrafficFiguresAreThoseOfTheWindow) {
  Scenario s = simtest::crowded_one_lane_scenario();  // 2 h
  s.output.event_log = true;
  // The first wait to begin after 50 min: the warm-up 1 ms into it.
  const simtest::SimRun probe = simtest::run_scenario(s);
  ASSERT_TRUE(probe.site);
  Millis wait_start{-1};
  for (const EventLogEntry& e : probe.result.event_log)
    if (e.event == "traffic_wait" && e.at >= Millis{50 * 60'000}) {
      wait_start = e.at;
      break;
    }
  ASSERT_GE(wait_start, Millis{0}) << "no robot waits at a mouth after 50 min";
  s.warm_up = wait_start + Millis{1};
  s.output.event_log = false;
  Scenario prefix = s;
  prefix.shift = s.warm_up;
  prefix.warm_up = Millis{0};
  const simtest::SimRun full_run = simtest::run_scenario(s),
                        first_run = simtest::run_scenario(prefix);
  ASSERT_TRUE(full_run.site && first_run.site);
  const SimResult &r = full_run.result, &first = first_run.result;
  ASSERT_TRUE(check_invariants(r).ok()) << check_invariants(r).error().message;
  const TrafficBooks &all = r.traffic, &before = first.traffic;
  ASSERT_TRUE(all.on() && before.on());
  // The snapshot is the run stopped at the warm-up, the open wait cut there.
  EXPECT_EQ(r.at_warm_up.traffic.robot_blocked_ms, before.robot_blocked_ms);
  EXPECT_EQ(r.at_warm_up.traffic.aisle_blocked_ms, before.aisle_blocked_ms);
  EXPECT_EQ(r.at_warm_up.traffic.aisle_entries, before.aisle_entries);
  EXPECT_EQ(r.at_warm_up.traffic.blocks, before.blocks);

  const int64_t blocked = blocked_ms(all) - blocked_ms(before);
  ASSERT_GT(blocked_ms(before), 0);
  ASSERT_GT(blocked, 0);
  const double window_ms = static_cast<double>((r.horizon - s.warm_up).count());
  const auto j = summary_json(s, r, compute_kpis(r));
  const auto& tj = j["traffic"];
  EXPECT_DOUBLE_EQ(tj["blocked_total_h"].get<double>(), static_cast<double>(blocked) / 3.6e6);
  EXPECT_DOUBLE_EQ(tj["blocked_mean_per_robot_s"].get<double>(),
                   static_cast<double>(blocked) / 1000.0 / s.robots.count);
  EXPECT_DOUBLE_EQ(tj["blocked_share_of_robot_time"].get<double>(),
                   static_cast<double>(blocked) / (s.robots.count * window_ms));
  EXPECT_EQ(tj["blocks"].get<int64_t>(), all.blocks - before.blocks);
  EXPECT_LE(tj["max_wait_s"].get<double>(), static_cast<double>(all.max_wait_ms) / 1000.0);
  ASSERT_FALSE(tj["worst_aisles"].empty());
  int64_t worst_before = std::numeric_limits<int64_t>::max();
  for (const auto& a : tj["worst_aisles"]) {
    size_t zi = 0;
    while (zi < all.aisle_number.size() && all.aisle_number[zi] != a["aisle"].get<int>()) ++zi;
    ASSERT_LT(zi, all.aisle_number.size());
    const int64_t in_window = all.aisle_blocked_ms[zi] - before.aisle_blocked_ms[zi];
    EXPECT_DOUBLE_EQ(a["blocked_s"].get<double>(), static_cast<double>(in_window) / 1000.0);
    EXPECT_EQ(a["blocks"].get<int64_t>(), all.aisle_blocks[zi] - before.aisle_blocks[zi]);
    EXPECT_EQ(a["entries"].get<int64_t>(), all.aisle_entries[zi] - before.aisle_entries[zi]);
    EXPECT_LE(in_window, worst_before) << "worst first";
    worst_before = in_window;
  }
  EXPECT_THAT(summary_table(s, r, compute_kpis(r)),
              HasSubstr(fmt::format("{:.2f}", static_cast<double>(blocked) / 3.6e6)));
}

// The window's orders balance: the orders open at the warm-up (counted
// here from orders.csv's records) plus those released in the window less
// those packed in it are those open at the end.
TEST(WarmUp, OrdersOpenAtTheWarmUpBalanceTheWindow) {
  const Scenario s = warm_scenario();
  const simtest::SimRun run = simtest::run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  int64_t open_at_warm_up = 0;
  for (const OrderRecord& o : r.orders)
    open_at_warm_up += o.release < kWarmUp && (!o.packed || *o.packed >= kWarmUp);
  ASSERT_GT(open_at_warm_up, 0);
  const Kpis k = compute_kpis(r);
  const auto j = summary_json(s, r, k);
  EXPECT_EQ(j["orders_open_at_warm_up"].get<int64_t>(), open_at_warm_up);
  EXPECT_EQ(open_at_warm_up + static_cast<int64_t>(k.get("orders_released")) -
                static_cast<int64_t>(k.get("orders_completed")),
            static_cast<int64_t>(k.get("orders_open")));
  EXPECT_THAT(summary_table(s, r, k),
              HasSubstr(fmt::format("{} / {:.0f}", open_at_warm_up, k.get("orders_open"))));
  Scenario without = s;
  without.warm_up = Millis{0};
  const simtest::SimRun plain = simtest::run_scenario(without);
  EXPECT_FALSE(summary_json(without, plain.result, compute_kpis(plain.result))
                   .contains("orders_open_at_warm_up"));
}

TEST(WarmUp, LeavesTheRunAsItWas) {
  Scenario without = warm_scenario();
  without.warm_up = Millis{0};
  const Scenario with = warm_scenario();
  auto site = SiteModel::build(with, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  auto a = simulate(without, **site);
  auto b = simulate(with, **site);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(visits_csv(**site, *a), visits_csv(**site, *b));
  EXPECT_EQ(orders_csv(*a), orders_csv(*b));
  EXPECT_EQ(timeseries_csv(*a), timeseries_csv(*b));
  EXPECT_EQ(a->events, b->events);
  // Over the whole run, the KPIs are the totals'.
  EXPECT_EQ(compute_kpis(*a).get("units"), static_cast<double>(a->units_picked));
  EXPECT_LT(compute_kpis(*b).get("units"), static_cast<double>(b->units_picked));
}

TEST(WarmUp, AWorldSteppedAtAnyTimesGivesTheSameKpis) {
  // Not on a bin edge, and in saturation mode (orders released when taken).
  Scenario s = warm_scenario();
  s.warm_up = Millis{1'234'567};
  s.orders.saturation = true;
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  auto reference = simulate(s, **site);
  ASSERT_TRUE(reference.ok()) << reference.error().message;
  auto world = World::create(s, **site, {});
  ASSERT_TRUE(world.ok()) << world.error().message;
  Rng gen(5);  // our own generator: the same steps on every standard library
  for (Millis t{0}; t < s.shift; t += Millis{gen.uniform_int(1, 400'000)}) {
    ASSERT_TRUE((*world)->advance_to(t).ok());
    // The books stay readable, the KPIs computable, before and after.
    EXPECT_GE(compute_kpis((*world)->books()).get("units"), 0);
  }
  ASSERT_TRUE((*world)->advance_to(s.shift).ok());
  auto stepped = (*world)->finish();
  ASSERT_TRUE(stepped.ok()) << stepped.error().message;
  EXPECT_EQ(compute_kpis(*stepped).values, compute_kpis(*reference).values);
  EXPECT_GT(stepped->at_warm_up.units_picked, 0);
}

TEST(WarmUp, IsCheckedAtLoadTimeWithTheKeyInTheMessage) {
  auto fine = resolve_scenario("", {"warm_up=30min"});
  ASSERT_TRUE(fine.ok()) << fine.error().message;
  EXPECT_EQ(fine->warm_up, kWarmUp);
  for (const char* bad : {"warm_up=8h", "warm_up=9h", "warm_up=-1s"}) {
    SCOPED_TRACE(bad);
    auto s = resolve_scenario("", {bad});
    ASSERT_FALSE(s.ok());
    EXPECT_THAT(s.error().message, HasSubstr("warm_up"));
  }
  auto shorter = resolve_scenario("", {"warm_up=1h", "shift=1h"});
  ASSERT_FALSE(shorter.ok());
  EXPECT_THAT(shorter.error().message, HasSubstr("less than shift"));
}

}  // namespace
}  // namespace fleetpick::sim
