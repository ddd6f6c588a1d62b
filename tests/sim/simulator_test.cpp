#include "fleetpick/sim/simulator.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <numeric>

#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

using simtest::run_scenario;
using simtest::SimRun;
using simtest::small_scenario;

std::string all_outputs(const Scenario& s, const SimRun& run) {
  const Kpis k = compute_kpis(run.result);
  return summary_json(s, run.result, k).dump() + visits_csv(*run.site, run.result) +
         orders_csv(run.result) + timeseries_csv(run.result) + events_csv(run.result);
}

TEST(Simulator, SameScenarioAndSeedGiveIdenticalBytes) {
  Scenario s = small_scenario();
  s.output.event_log = true;
  const SimRun a = run_scenario(s, 0, 1);
  const SimRun b = run_scenario(s, 0, 2);  // thread count of the site build must not matter
  ASSERT_GT(a.result.visits.size(), 100u);
  EXPECT_EQ(all_outputs(s, a), all_outputs(s, b));
  const SimRun other = run_scenario(s, 1);
  EXPECT_NE(all_outputs(s, a), all_outputs(s, other)) << "replications must use other streams";
}

void expect_consistent_accounting(const Scenario& s, const SimResult& r) {
  ASSERT_TRUE(check_invariants(r).ok()) << check_invariants(r).error().message;
  const int64_t horizon = r.horizon.count();
  // Every robot and picker is in exactly one state at every instant.
  EXPECT_EQ(std::accumulate(r.robot_state_ms.begin(), r.robot_state_ms.end(), int64_t{0}),
            r.robots * horizon);
  EXPECT_EQ(std::accumulate(r.picker_state_ms.begin(), r.picker_state_ms.end(), int64_t{0}),
            r.pickers * horizon);
  // A robot being served is exactly a picker picking.
  EXPECT_EQ(r.robot_state_ms[static_cast<size_t>(RobotState::kServed)],
            r.picker_state_ms[static_cast<size_t>(PickerState::kPicking)]);
  // The time series add up to the totals.
  for (int st = 0; st < kRobotStates; ++st) {
    const auto& bins = r.series.robot_state_ms[static_cast<size_t>(st)];
    EXPECT_EQ(std::accumulate(bins.begin(), bins.end(), int64_t{0}),
              r.robot_state_ms[static_cast<size_t>(st)]);
  }
  EXPECT_EQ(std::accumulate(r.series.lines.begin(), r.series.lines.end(), int64_t{0}),
            r.lines_picked);
  EXPECT_EQ(std::accumulate(r.series.units.begin(), r.series.units.end(), int64_t{0}),
            r.units_picked);
  // Robot dwell time = the closed visits' dwell + what is still open at the end.
  int64_t closed_dwell = 0, skips = 0;
  for (const auto& v : r.visits) {
    closed_dwell +=
        std::min(v.dwell_end, r.horizon).count() - std::min(v.arrival, r.horizon).count();
    if (!v.served) {
      ++skips;
      EXPECT_EQ(v.dwell(), s.policy.max_dwell) << "a robot leaves exactly at max dwell";
    }
  }
  EXPECT_LE(closed_dwell, r.robot_state_ms[static_cast<size_t>(RobotState::kDwelling)]);
  if (r.visits_open_at_end == 0) {
    EXPECT_EQ(closed_dwell, r.robot_state_ms[static_cast<size_t>(RobotState::kDwelling)]);
  }
  if (!s.policy.skipping_enabled) {
    EXPECT_EQ(skips, 0);
  }
}

TEST(Simulator, InvariantsHoldOnEveryShippedScenario) {
  int checked = 0;
  for (const std::filesystem::path& file : simtest::shipped_scenario_files()) {
    SCOPED_TRACE(file.string());
    auto s = load_scenario_file(file.string());
    ASSERT_TRUE(s.ok()) << s.error().message;
    if (s->name == "default")
      s->shift = Millis{3'600'000};  // the full shift is the benchmark's job
    const SimRun run = run_scenario(*s);
    ASSERT_TRUE(run.site);
    EXPECT_GT(run.result.lines_picked, 0);
    expect_consistent_accounting(*s, run.result);
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

TEST(Simulator, LittlesLawHoldsForOrders) {
  Scenario s = small_scenario();
  s.shift = Millis{12 * 3'600'000};
  const SimRun run = run_scenario(s);
  const SimResult& r = run.result;
  const double T = static_cast<double>(r.horizon.count());
  const double L = r.order_wip_area / T;  // time-average orders in the system
  // Arrival rate and mean time in system, with orders still open at the end
  // counted up to the horizon: then L = lambda * W holds exactly on the window.
  double in_system = 0;
  for (const auto& o : r.orders)
    in_system +=
        static_cast<double>((o.packed ? *o.packed : r.horizon).count() - o.release.count());
  const double lambda = static_cast<double>(r.orders.size()) / T;
  EXPECT_NEAR(L, lambda * in_system / static_cast<double>(r.orders.size()), 1e-6 * L);
  // And with completed orders only, within sampling error of the end effect.
  const Kpis k = compute_kpis(r);
  const double lambda_done = k.get("orders_completed") / T;
  EXPECT_NEAR(L, lambda_done * k.get("order_cycle_mean_s") * 1000.0, 0.05 * L);
}

TEST(Simulator, UtilisationLawHoldsForPickers) {
  const SimRun run = run_scenario(small_scenario());
  const SimResult& r = run.result;
  double service_ms = 0;
  int64_t served = 0;
  for (const auto& v : r.visits)
    if (v.served) {
      service_ms +=
          static_cast<double>(std::min(v.service_end, r.horizon).count() - v.dwell_end.count());
      ++served;
    }
  const double T = static_cast<double>(r.horizon.count());
  const double throughput = static_cast<double>(served) / T;
  const double mean_service = service_ms / static_cast<double>(served);
  const double picking_utilisation =
      static_cast<double>(r.picker_state_ms[static_cast<size_t>(PickerState::kPicking)]) /
      (r.pickers * T);
  // U = X * S / c
  EXPECT_NEAR(picking_utilisation, throughput * mean_service / r.pickers, 1e-9);
  EXPECT_GT(picking_utilisation, 0.05);
}

TEST(Simulator, UnderstaffedSiteSkipsAndReturns) {
  Scenario s = small_scenario();
  s.pickers.count = 2;
  s.orders.stream.orders_per_hour = 400;
  s.policy.max_dwell = Millis{30'000};
  const SimRun run = run_scenario(s);
  const Kpis k = compute_kpis(run.result);
  EXPECT_GT(k.get("skips"), 10);
  EXPECT_GT(k.get("returns"), 0);
  EXPECT_LE(k.get("returns"), k.get("skips") + 1e-9);
  expect_consistent_accounting(s, run.result);

  s.policy.skipping_enabled = false;
  const SimRun baseline = run_scenario(s);
  EXPECT_EQ(compute_kpis(baseline.result).get("skips"), 0);
  expect_consistent_accounting(s, baseline.result);
}

TEST(Simulator, ARobotWithOneItemLeftNeverSkips) {
  // ¶0065: with no other item in the order, the robot waits until served.
  Scenario s = small_scenario();
  s.order_server.totes_per_robot = 1;
  s.orders.stream.lines_per_order = FixedCount{1};
  s.pickers.count = 1;
  s.policy.max_dwell = Millis{1'000};
  const SimRun run = run_scenario(s);
  EXPECT_EQ(compute_kpis(run.result).get("skips"), 0);
  EXPECT_EQ(run.result.policy_decisions, 0u);
  EXPECT_GT(compute_kpis(run.result).get("dwell_max_s"), 1.0);
}

TEST(Simulator, NoPickersMeansNothingIsPicked) {
  Scenario s = small_scenario();
  s.pickers.count = 0;
  const SimRun run = run_scenario(s);
  EXPECT_EQ(run.result.lines_picked, 0);
  EXPECT_TRUE(check_invariants(run.result).ok());
}

TEST(Simulator, ZoneAwarePickersOnlyServeTheirZone) {
  Scenario s = small_scenario();
  s.pickers.awareness = PickerAwareness::kZone;
  s.pickers.zones = 3;
  s.pickers.count = 3;
  const SimRun run = run_scenario(s);
  // Picker p has zone p % 3; aisles 1-2 -> zone 0, 3-4 -> 1, 5-6 -> 2.
  int checked = 0;
  for (const auto& v : run.result.visits) {
    if (!v.served) continue;
    const int aisle = run.site->place(v.site).aisle;
    if (aisle == 0) continue;
    EXPECT_EQ((aisle - 1) * 3 / 6, v.picker % 3) << "aisle " << aisle << " picker " << v.picker;
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

TEST(Simulator, SkipReasonsAppearInTheEventLog) {
  Scenario s = small_scenario();
  s.pickers.count = 1;
  s.orders.stream.orders_per_hour = 400;
  s.policy.max_dwell = Millis{20'000};
  s.output.event_log = true;
  const SimRun run = run_scenario(s);
  int64_t skip_events = 0, dispatches = 0;
  for (const auto& e : run.result.event_log) {
    if (e.event == "skip") ++skip_events;
    if (e.event == "picker_dispatch") ++dispatches;
  }
  EXPECT_EQ(skip_events, static_cast<int64_t>(compute_kpis(run.result).get("skips")));
  EXPECT_GT(dispatches, 0);
}

}  // namespace
}  // namespace fleetpick::sim

namespace fleetpick::sim {
namespace {

TEST(Saturation, TheBacklogNeverRunsDryAndOnlyTakenOrdersCount) {
  Scenario demand = simtest::small_scenario();
  Scenario saturated = demand;
  saturated.orders.saturation = true;
  const SimRun d = simtest::run_scenario(demand);
  const SimRun s = simtest::run_scenario(saturated);
  ASSERT_TRUE(check_invariants(s.result).ok()) << check_invariants(s.result).error().message;
  const SimResult& r = s.result;
  // Every order in the result was taken by a robot, and released then.
  ASSERT_FALSE(r.orders.empty());
  int64_t lines = 0;
  for (const OrderRecord& o : r.orders) {
    ASSERT_TRUE(o.inducted.has_value());
    EXPECT_EQ(o.release, *o.inducted);
    lines += o.lines;
  }
  EXPECT_EQ(lines, r.lines_total);
  EXPECT_LT(r.orders.size(), saturation_order_count(saturated));  // the pool was not exhausted
  // No robot ever parks idle for want of work, so the maximum sustainable
  // rate is above the demand-bound one.
  EXPECT_EQ(r.robot_state_ms[static_cast<size_t>(RobotState::kIdle)], 0);
  EXPECT_GT(compute_kpis(r).get("units_per_hour"), compute_kpis(d.result).get("units_per_hour"));
  // Little's law on the window holds with the order entering when taken.
  const double T = static_cast<double>(r.horizon.count());
  double in_system = 0;
  for (const auto& o : r.orders)
    in_system +=
        static_cast<double>((o.packed ? *o.packed : r.horizon).count() - o.release.count());
  EXPECT_NEAR(r.order_wip_area / T, in_system / T, 1e-6 * in_system / T);
}

TEST(Saturation, NeedsGeneratedOrders) {
  Scenario s = simtest::small_scenario();
  s.orders.saturation = true;
  s.orders.source = OrderSource::kCsv;
  s.orders.csv = "orders.csv";
  ASSERT_FALSE(validate_scenario(s).ok());
  EXPECT_NE(
      validate_scenario(s).error().message.find("orders.saturation: needs orders.source poisson"),
      std::string::npos);
}

}  // namespace
}  // namespace fleetpick::sim

namespace fleetpick::sim {
namespace {

// An understaffed site where pickers are often on their way when max dwell
// passes: the gates the dwell module owns, seen through the simulator.
Scenario en_route_scenario() {
  Scenario s = simtest::small_scenario();
  s.pickers.count = 2;
  s.orders.stream.orders_per_hour = 400;
  s.policy.max_dwell = Millis{30'000};
  s.policy.max_skips_per_item = 0;
  s.output.event_log = true;
  return s;
}

int skips_with_picker_on_the_way(const SimResult& r) {
  int n = 0;
  for (const auto& e : r.event_log) n += std::string(e.event) == "skip" && e.picker >= 0;
  return n;
}

TEST(DwellGates, ARobotWaitsForAPickerAlreadyOnTheWayAndIsAskedAgain) {
  Scenario s = en_route_scenario();
  s.policy.skip_if_picker_en_route = false;
  const SimRun waits = simtest::run_scenario(s);
  ASSERT_TRUE(check_invariants(waits.result).ok());
  EXPECT_EQ(skips_with_picker_on_the_way(waits.result), 0);
  // Keep-waiting answers are followed by new questions: some robot is asked
  // twice at one stop, recheck_interval apart.
  std::map<int32_t, Millis> last_ask;  // robot -> time of its last question
  int asked_again = 0;
  for (const auto& e : waits.result.event_log) {
    if (e.event == "policy_ask") {
      auto it = last_ask.find(e.robot);
      if (it != last_ask.end() && e.at - it->second == s.policy.recheck_interval) ++asked_again;
      last_ask[e.robot] = e.at;
    } else if (e.event == "arrive_stop" || e.event == "service_start" || e.event == "skip") {
      last_ask.erase(e.robot);
    }
  }
  EXPECT_GT(asked_again, 0);

  // Allowed to leave a walking picker behind (threshold 0), it does.
  s.policy.skip_if_picker_en_route = true;
  s.policy.en_route_eta_threshold = Millis{0};
  const SimRun leaves = simtest::run_scenario(s);
  ASSERT_TRUE(check_invariants(leaves.result).ok());
  EXPECT_GT(skips_with_picker_on_the_way(leaves.result), 0);
}

TEST(DwellGates, TheSkipLimitHoldsInTheSimulator) {
  Scenario s = en_route_scenario();
  s.policy.max_skips_per_item = 1;
  const SimRun run = simtest::run_scenario(s);
  EXPECT_GT(compute_kpis(run.result).get("skips"), 0);
  EXPECT_EQ(compute_kpis(run.result).get("skipped_twice"), 0);
  s.policy.max_skips_per_item = 0;  // unlimited: the same site skips some items twice
  EXPECT_GT(compute_kpis(simtest::run_scenario(s).result).get("skipped_twice"), 0);
}

}  // namespace
}  // namespace fleetpick::sim
