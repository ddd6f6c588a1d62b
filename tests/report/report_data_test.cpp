// The report's data from a run: its fleet-time and traffic figures are
// summary.json's, the KPIs' window, with a warm-up too.
#include "fleetpick/report/report_data.h"

#include <gtest/gtest.h>

#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "sim/sim_test_util.h"

namespace fleetpick {
namespace {

// A run of `s` under a 45 min warm-up, its report data and its summary.json.
struct WarmRun {
  sim::simtest::SimRun run;
  nlohmann::ordered_json data;
  nlohmann::ordered_json summary;
};
WarmRun warm_run(sim::Scenario s) {
  s.warm_up = Millis{45 * 60'000};
  WarmRun w;
  w.run = sim::simtest::run_scenario(s);
  EXPECT_TRUE(w.run.site);
  if (!w.run.site) return w;
  w.data = report::simulate_report_data(s, *w.run.site, w.run.result);
  w.summary = sim::summary_json(s, w.run.result, sim::compute_kpis(w.run.result));
  return w;
}

TEST(ReportData, TheFleetsTimeIsSummaryJsonsUnderAWarmUp) {
  const WarmRun w = warm_run(sim::simtest::small_scenario());
  const auto &data = w.data, &summary = w.summary;
  const sim::simtest::SimRun& run = w.run;
  ASSERT_TRUE(data.contains("robot_time") && data.contains("picker_time"));
  for (const auto& [state, share] : summary["robot_time"].items()) {
    SCOPED_TRACE(state);
    EXPECT_DOUBLE_EQ(data["robot_time"][state].get<double>(), share.get<double>());
  }
  for (const auto& [state, share] : summary["picker_time"].items()) {
    SCOPED_TRACE(state);
    EXPECT_DOUBLE_EQ(data["picker_time"][state].get<double>(), share.get<double>());
  }
  EXPECT_LT(data["picker_time"]["distance_m"].get<double>(), run.result.picker_distance_m)
      << "the distance walked before the warm-up is left out";
}

// The congestion layer's figures are summary.json's under a warm-up too.
TEST(ReportData, TheTrafficFiguresAreSummaryJsonsUnderAWarmUp) {
  const WarmRun w = warm_run(sim::simtest::crowded_one_lane_scenario());
  const auto &data = w.data, &summary = w.summary;
  const sim::simtest::SimRun& run = w.run;
  ASSERT_TRUE(data.contains("traffic") && summary.contains("traffic"));
  EXPECT_DOUBLE_EQ(data["traffic"]["blocked_total_h"].get<double>(),
                   summary["traffic"]["blocked_total_h"].get<double>());
  EXPECT_DOUBLE_EQ(data["traffic"]["blocked_mean_per_robot_s"].get<double>(),
                   summary["traffic"]["blocked_mean_per_robot_s"].get<double>());
  EXPECT_LT(data["traffic"]["blocked_total_h"].get<double>(),
            static_cast<double>(sim::blocked_ms(run.result.traffic)) / 3.6e6)
      << "the time blocked before the warm-up is left out";
  // Each aisle's figure is the window's: its worst aisles' agree.
  for (const auto& worst : summary["traffic"]["worst_aisles"]) {
    bool found = false;
    for (const auto& a : data["traffic"]["aisles"])
      if (a["number"] == worst["aisle"]) {
        found = true;
        EXPECT_DOUBLE_EQ(a["blocked_s"].get<double>(), worst["blocked_s"].get<double>());
        EXPECT_EQ(a["blocks"], worst["blocks"]);
      }
    EXPECT_TRUE(found) << worst["aisle"];
  }
}

}  // namespace
}  // namespace fleetpick
