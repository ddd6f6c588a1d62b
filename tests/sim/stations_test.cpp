// Several induction and packing stations (docs/model.md "Stations"): the
// station rule as a pure function (controller/station_choice.h) on hand-built
// cases, and whole runs on two-station layouts: every station serves robots
// and has its KPIs in the outputs, the invariants hold and the state times
// add up on every shipped scenario, and a run is deterministic.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "fleetpick/controller/station_choice.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/sim/simulator.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

using controller::choose_station;
using controller::StationCandidate;
using simtest::expect_state_times_add_up;
using simtest::run_scenario;
using simtest::small_scenario;
using ::testing::HasSubstr;
using ::testing::Not;

TEST(StationChoice, NearestTakesTheShortestThenTheFirst) {
  const std::vector<StationCandidate> c = {{30, 0}, {12, 5}, {12, 0}, {40, 0}};
  EXPECT_EQ(choose_station(StationRule::kNearest, c), 1u);  // 12 m, first of the two
  const std::vector<StationCandidate> one = {{7, 9}};
  EXPECT_EQ(choose_station(StationRule::kNearest, one), 0u);
}

TEST(StationChoice, LeastQueuedTakesTheEmptiestThenTheNearest) {
  const std::vector<StationCandidate> c = {{10, 2}, {50, 1}, {30, 1}, {5, 3}};
  EXPECT_EQ(choose_station(StationRule::kLeastQueued, c), 2u);  // 1 queued, 30 m < 50 m
  const std::vector<StationCandidate> tie = {{20, 1}, {20, 1}};
  EXPECT_EQ(choose_station(StationRule::kLeastQueued, tie), 0u);
}

TEST(StationChoice, TheRulesDifferOnALoadedStation) {
  // The near station has a queue, the far one none.
  const std::vector<StationCandidate> c = {{8, 4}, {35, 0}};
  EXPECT_EQ(choose_station(StationRule::kNearest, c), 0u);
  EXPECT_EQ(choose_station(StationRule::kLeastQueued, c), 1u);
}

Scenario two_station_scenario(StationRule rule) {
  Scenario s = small_scenario();
  s.shift = Millis{3'600'000};
  s.layout.generate.induction_stations = 2;
  s.layout.generate.packing_stations = 2;
  s.layout.generate.station_spacing_m = 5.0;
  s.stations.rule = rule;
  return s;
}

TEST(Stations, ATwoStationLayoutUsesEveryStationUnderEitherRule) {
  for (StationRule rule : {StationRule::kNearest, StationRule::kLeastQueued}) {
    SCOPED_TRACE(rule == StationRule::kNearest ? "nearest" : "least_queued");
    const Scenario s = two_station_scenario(rule);
    const auto run = run_scenario(s);
    ASSERT_TRUE(run.site);
    ASSERT_EQ(run.site->induction_sites().size(), 2u);
    ASSERT_EQ(run.site->packing_sites().size(), 2u);
    const SimResult& r = run.result;
    expect_state_times_add_up(r);
    ASSERT_EQ(r.stations.size(), 4u);
    int64_t packed_robots = 0;
    for (const StationStats& st : r.stations) {
      SCOPED_TRACE(st.name);
      EXPECT_GT(st.served, 0);
      if (!st.induction) packed_robots += st.served;
    }
    EXPECT_GT(r.lines_picked, 0);
    // Every order packed was unloaded at one of the two packing stations.
    EXPECT_GT(packed_robots, 0);
    // The per-station KPIs are in summary.json, one entry per station.
    const auto j = summary_json(s, r, compute_kpis(r));
    ASSERT_TRUE(j.contains("stations"));
    ASSERT_EQ(j["stations"].size(), 4u);
    EXPECT_EQ(j["stations"][0]["kind"], "induction");
    EXPECT_EQ(j["stations"][3]["kind"], "packing");
    EXPECT_EQ(j["stations"][2]["robots_served"], r.stations[2].served);
  }
}

// Packing far slower than the robots bring work: queues that never drain.
// The robots still queued at the end are counted with their wait so far,
// which the served robots' mean alone would hide.
TEST(Stations, RobotsStillQueuedAtTheEndAreCountedWithTheirWaitSoFar) {
  Scenario s = two_station_scenario(StationRule::kNearest);
  s.packing.lanes = 1;
  s.packing.time_s = Fixed{600};
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_state_times_add_up(r);
  const auto j = summary_json(s, r, compute_kpis(r));
  const std::string table = summary_table(s, r, compute_kpis(r));
  int64_t queued = 0;
  for (size_t k = 0; k < r.stations.size(); ++k) {
    const StationStats& st = r.stations[k];
    SCOPED_TRACE(st.name);
    queued += st.queued_at_end;
    EXPECT_EQ(j["stations"][k]["robots_queued_at_end"], st.queued_at_end);
    if (st.queued_at_end == 0) {
      EXPECT_EQ(st.queued_at_end_wait_ms, 0);
      continue;
    }
    // Each waited more than nothing and less than the shift; the packing
    // queue's longest waits are longer than the ones it served.
    EXPECT_GT(st.queued_at_end_wait_ms, 0);
    EXPECT_LT(st.queued_at_end_wait_ms, st.queued_at_end * r.horizon.count());
    EXPECT_DOUBLE_EQ(j["stations"][k]["queued_at_end_wait_mean_s"].get<double>(),
                     static_cast<double>(st.queued_at_end_wait_ms) / 1000.0 /
                         static_cast<double>(st.queued_at_end));
    EXPECT_NE(table.find(fmt::format("; {} still queued at the end", st.queued_at_end)),
              std::string::npos);
  }
  EXPECT_GT(queued, 0) << "the packing queues should not drain here";
}

// One station of each kind: its figures are left out while its queue
// drains (the outputs stay as they were), and written when it does not.
TEST(Stations, AOneStationQueueThatNeverDrainsIsShown) {
  Scenario s = simtest::small_scenario();
  const auto drains = run_scenario(s);
  ASSERT_TRUE(drains.site);
  ASSERT_EQ(drains.result.stations.size(), 2u);
  EXPECT_EQ(drains.result.stations[1].queued_at_end, 0);
  EXPECT_FALSE(summary_json(s, drains.result, compute_kpis(drains.result)).contains("stations"));
  EXPECT_THAT(summary_table(s, drains.result, compute_kpis(drains.result)),
              Not(HasSubstr("Station ")));

  s.packing.lanes = 1;
  s.packing.time_s = Fixed{600};
  const auto jammed = run_scenario(s);
  ASSERT_TRUE(jammed.site);
  const StationStats& packing = jammed.result.stations[1];
  ASSERT_FALSE(packing.induction);
  ASSERT_GT(packing.queued_at_end, 0);
  const auto j = summary_json(s, jammed.result, compute_kpis(jammed.result));
  ASSERT_TRUE(j.contains("stations"));
  EXPECT_EQ(j["stations"][1]["robots_queued_at_end"], packing.queued_at_end);
  EXPECT_THAT(summary_table(s, jammed.result, compute_kpis(jammed.result)),
              HasSubstr(fmt::format("; {} still queued at the end", packing.queued_at_end)));
}

TEST(Stations, TheRuleChangesHowTheWorkIsSpread) {
  const auto nearest = run_scenario(two_station_scenario(StationRule::kNearest));
  const auto least = run_scenario(two_station_scenario(StationRule::kLeastQueued));
  ASSERT_TRUE(nearest.site && least.site);
  std::vector<int64_t> a, b;
  for (const auto& st : nearest.result.stations) a.push_back(st.served);
  for (const auto& st : least.result.stations) b.push_back(st.served);
  EXPECT_NE(a, b);
}

TEST(Stations, OneStationOfEachKindWritesNoStationSection) {
  const Scenario s = small_scenario();
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  ASSERT_EQ(run.result.stations.size(), 2u);
  EXPECT_FALSE(summary_json(s, run.result, compute_kpis(run.result)).contains("stations"));
}

TEST(Stations, ARunIsDeterministic) {
  const Scenario s = two_station_scenario(StationRule::kLeastQueued);
  const auto a = run_scenario(s);
  const auto b = run_scenario(s);
  simtest::expect_same_run_files(s, a, s, b);
}

// Every shipped scenario with a generated layout, given two stations of each
// kind under each rule, for an hour: the invariants hold and the state times
// add up.
TEST(Stations, InvariantsHoldOnEveryShippedScenarioWithTwoStations) {
  int checked = 0;
  for (const std::filesystem::path& file : simtest::shipped_scenario_files()) {
    SCOPED_TRACE(file.string());
    auto s = load_scenario_file(file.string());
    ASSERT_TRUE(s.ok()) << s.error().message;
    if (s->layout.source != LayoutSource::kGenerate) continue;
    s->shift = std::min(s->shift, Millis{3'600'000});
    s->layout.generate.induction_stations = 2;
    s->layout.generate.packing_stations = 2;
    for (StationRule rule : {StationRule::kNearest, StationRule::kLeastQueued}) {
      s->stations.rule = rule;
      const auto run = run_scenario(*s);
      ASSERT_TRUE(run.site);
      expect_state_times_add_up(run.result);
      EXPECT_GT(run.result.lines_picked, 0);
    }
    ++checked;
  }
  EXPECT_GE(checked, 4);
}

}  // namespace
}  // namespace fleetpick::sim
