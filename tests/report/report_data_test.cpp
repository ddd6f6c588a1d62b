// The report's data from a run: its fleet-time figures are summary.json's,
// the KPIs' window, with a warm-up too.
#include "fleetpick/report/report_data.h"

#include <gtest/gtest.h>

#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "sim/sim_test_util.h"

namespace fleetpick {
namespace {

TEST(ReportData, TheFleetsTimeIsSummaryJsonsUnderAWarmUp) {
  sim::Scenario s = sim::simtest::small_scenario();
  s.warm_up = Millis{45 * 60'000};
  const sim::simtest::SimRun run = sim::simtest::run_scenario(s);
  ASSERT_TRUE(run.site);
  const auto data = report::simulate_report_data(s, *run.site, run.result);
  const auto summary = sim::summary_json(s, run.result, sim::compute_kpis(run.result));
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

}  // namespace
}  // namespace fleetpick
