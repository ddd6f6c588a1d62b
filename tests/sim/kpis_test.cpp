// Kpis lookup: an unknown key is never read as 0. Whether a run kept up
// with its demand (keeps_up).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "fleetpick/core/rng.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "sim/sim_test_util.h"

namespace fleetpick::sim {
namespace {

Kpis numbered_kpis() {
  Kpis k;
  for (size_t i = 0; i < kpi_definitions().size(); ++i)
    k.values.push_back(static_cast<double>(i) + 0.5);
  return k;
}

TEST(Kpis, GetAndFindReturnTheValueOfEveryDefinedKey) {
  const Kpis k = numbered_kpis();
  const auto& defs = kpi_definitions();
  for (size_t i = 0; i < defs.size(); ++i) {
    SCOPED_TRACE(defs[i].key);
    EXPECT_EQ(k.get(defs[i].key), static_cast<double>(i) + 0.5);
    ASSERT_TRUE(k.find(defs[i].key).has_value());
    EXPECT_EQ(*k.find(defs[i].key), static_cast<double>(i) + 0.5);
  }
}

TEST(Kpis, UnknownKeyIsNotZero) {
  const Kpis k = numbered_kpis();
  EXPECT_FALSE(k.find("skip").has_value());  // "skips" is the key
  EXPECT_FALSE(k.find("").has_value());
  try {
    (void)k.get("skip");
    FAIL() << "get of an unknown key returned a value";
  } catch (const std::out_of_range& e) {
    EXPECT_EQ(std::string(e.what()), "Kpis::get: no KPI has the key 'skip'");
  }
}

TEST(Kpis, EveryKeyTheTerminalTableReadsExists) {
  // summary_table reads its KPIs by name: after a rename it must fail here,
  // not print 0.
  const simtest::SimRun run = simtest::run_scenario(simtest::small_scenario());
  ASSERT_TRUE(run.site);
  const Kpis k = compute_kpis(run.result);
  std::string table;
  EXPECT_NO_THROW(table = summary_table(simtest::small_scenario(), run.result, k));
  EXPECT_NE(table.find("Units per hour"), std::string::npos);
  EXPECT_GT(k.get("units_per_hour"), 0);
}

// The header gives the shift in tenths of an hour where that is exact, and
// as written otherwise: a 90 s run once read "0.0 h shift".
TEST(Kpis, TheTableHeaderShowsAShortShiftAsWritten) {
  Scenario s = simtest::small_scenario();
  s.shift = Millis{90'000};
  const simtest::SimRun short_run = simtest::run_scenario(s);
  ASSERT_TRUE(short_run.site);
  const std::string table = summary_table(s, short_run.result, compute_kpis(short_run.result));
  EXPECT_NE(table.find("pickers, 90s shift\n"), std::string::npos) << table;
  s.shift = Millis{30 * 60'000};
  const simtest::SimRun half = simtest::run_scenario(s);
  EXPECT_NE(summary_table(s, half.result, compute_kpis(half.result)).find("pickers, 0.5 h shift\n"),
            std::string::npos);
}

// The small site keeps up with its 240 orders/h (its queue at the end is
// under one fleet load); with one robot it cannot: the orders waiting at the
// end are more than the fleet carries, keeps_up is 0 and the table warns.
// Under saturation nothing waits released, and the site keeps up.
TEST(KeepsUp, ARunWhoseQueueGrewFallsBehindItsDemand) {
  Scenario s = simtest::small_scenario();
  const simtest::SimRun ok = simtest::run_scenario(s);
  ASSERT_TRUE(ok.site);
  EXPECT_EQ(ok.result.fleet_order_capacity, 10 * s.order_server.totes_per_robot);
  EXPECT_LE(ok.result.orders_waiting_at_end, ok.result.fleet_order_capacity);
  EXPECT_EQ(compute_kpis(ok.result).get("keeps_up"), 1.0);
  EXPECT_EQ(summary_table(s, ok.result, compute_kpis(ok.result)).find("falls behind"),
            std::string::npos);

  s.robots.count = 1;
  const simtest::SimRun behind = simtest::run_scenario(s);
  ASSERT_TRUE(behind.site);
  const Kpis k = compute_kpis(behind.result);
  EXPECT_EQ(behind.result.fleet_order_capacity, s.order_server.totes_per_robot);
  EXPECT_GT(behind.result.orders_waiting_at_end, 100);
  EXPECT_EQ(k.get("orders_waiting"), static_cast<double>(behind.result.orders_waiting_at_end));
  EXPECT_EQ(k.get("keeps_up"), 0.0);
  // Every order released is packed, on a robot or waiting.
  EXPECT_LE(k.get("orders_completed") + k.get("orders_waiting"), k.get("orders_released"));
  EXPECT_NE(
      summary_table(s, behind.result, k)
          .find(fmt::format("warning: the site falls behind its demand: {} orders wait for "
                            "a robot at the end, more than the {} its fleet carries",
                            behind.result.orders_waiting_at_end, s.order_server.totes_per_robot)),
      std::string::npos);

  // No picker: nothing is packed, so there is no cycle time to show.
  Scenario nobody = simtest::small_scenario();
  nobody.pickers.count = 0;
  nobody.shift = Millis{1'800'000};
  const simtest::SimRun idle = simtest::run_scenario(nobody);
  ASSERT_TRUE(idle.site);
  const Kpis none = compute_kpis(idle.result);
  ASSERT_EQ(none.get("orders_completed"), 0.0);
  EXPECT_NE(summary_table(nobody, idle.result, none).find("n/a (none packed)"), std::string::npos);

  // Under saturation an order is released when a robot takes it: the pool
  // behind is the WMS's backlog, and none of it waits released (it once
  // counted the whole unreleased pool as waiting, more than were open).
  s.orders.saturation = true;
  const simtest::SimRun saturated = simtest::run_scenario(s);
  ASSERT_TRUE(saturated.site);
  const Kpis full = compute_kpis(saturated.result);
  EXPECT_EQ(saturated.result.orders_waiting_at_end, 0);
  EXPECT_EQ(full.get("orders_waiting"), 0.0);
  EXPECT_GT(full.get("orders_open"), 0.0);  // on the robot
  EXPECT_EQ(full.get("keeps_up"), 1.0);
}

}  // namespace
}  // namespace fleetpick::sim

namespace fleetpick::sim {
namespace {

// summarize() against the plain definition (std::sort, then the nearest
// rank), on samples large enough for its radix sort: mixed signs, ties,
// a constant run, and the integer-millisecond values a run produces.
Summary reference_summary(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  Summary s;
  s.count = v.size();
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  auto rank = [&](double q) {
    size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::clamp<size_t>(k, 1, v.size()) - 1];
  };
  s.p50 = rank(0.5), s.p90 = rank(0.9), s.p95 = rank(0.95), s.p99 = rank(0.99);
  s.max = v.back();
  return s;
}

TEST(Summarize, MatchesSortAndNearestRankOnLargeSamples) {
  Rng rng(7, StreamKind::kOrderContent, 0);
  std::vector<std::vector<double>> samples;
  std::vector<double> mixed, millis, constant(5000, 42.5);
  for (int i = 0; i < 20000; ++i) mixed.push_back((rng.uniform01() - 0.3) * 1e6);
  for (int i = 0; i < 50000; ++i)
    millis.push_back(static_cast<double>(static_cast<int64_t>(rng.uniform01() * 900000)) / 1000);
  for (int i = 0; i < 300; ++i) mixed.push_back(mixed[static_cast<size_t>(i) * 7]);  // ties
  samples = {mixed, millis, constant, {3.0, -1.0, 2.0}};
  for (const auto& sample : samples) {
    SCOPED_TRACE(sample.size());
    const Summary got = summarize(sample), want = reference_summary(sample);
    EXPECT_EQ(got.count, want.count);
    EXPECT_EQ(got.mean, want.mean);  // the same order of summation: the same bits
    EXPECT_EQ(got.p50, want.p50);
    EXPECT_EQ(got.p90, want.p90);
    EXPECT_EQ(got.p95, want.p95);
    EXPECT_EQ(got.p99, want.p99);
    EXPECT_EQ(got.max, want.max);
  }
}

}  // namespace
}  // namespace fleetpick::sim
