// Shared helpers for simulator tests: small scenarios, a run wrapper, the
// shipped scenario files, and the check that state times add up.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <numeric>
#include <vector>

#include "fleetpick/sim/output.h"
#include "fleetpick/sim/simulator.h"

namespace fleetpick::sim::simtest {

inline Scenario small_scenario() {
  Scenario s = default_scenario();
  s.name = "test-small";
  s.shift = Millis{2 * 3'600'000};
  s.layout.generate.aisles = 6;
  s.layout.generate.bays_per_side = 12;
  s.orders.stream.profile.clear();
  s.orders.stream.orders_per_hour = 240;
  s.robots.count = 10;
  s.pickers.count = 3;
  s.policy.max_dwell = Millis{45'000};
  return s;
}

// small_scenario with traffic.model: zones in one-lane aisles, crowded
// enough (20 robots, 600 orders/h) that robots queue at aisle mouths.
inline Scenario crowded_one_lane_scenario() {
  Scenario s = small_scenario();
  s.name = "test-one-lane";
  s.layout.generate.aisle_width_m = 1.6;
  s.traffic.model = TrafficModel::kZones;
  s.robots.count = 20;
  s.orders.stream.orders_per_hour = 600;
  return s;
}

struct SimRun {
  std::unique_ptr<SiteModel> site;
  SimResult result;
};

inline SimRun run_scenario(const Scenario& s, uint32_t replication = 0, int threads = 2) {
  auto site = SiteModel::build(s, threads);
  EXPECT_TRUE(site.ok()) << (site.ok() ? "" : site.error().message);
  if (!site) return {};
  auto result = simulate(s, **site, replication);
  EXPECT_TRUE(result.ok()) << (result.ok() ? "" : result.error().message);
  if (!result) return {};
  return SimRun{std::move(site).value(), std::move(result).value()};
}

// Two runs wrote the same run files, byte for byte (determinism, or a
// feature switched off leaving the outputs as they were).
inline void expect_same_run_files(const Scenario& sa, const SimRun& a, const Scenario& sb,
                                  const SimRun& b) {
  ASSERT_TRUE(a.site && b.site);
  const auto fa = run_files(sa, *a.site, a.result);
  const auto fb = run_files(sb, *b.site, b.result);
  ASSERT_EQ(fa.size(), fb.size());
  for (size_t i = 0; i < fa.size(); ++i) {
    SCOPED_TRACE(fa[i].name);
    EXPECT_EQ(fa[i].content, fb[i].content);
  }
}

// Every scenarios/*.yaml of the source tree, sorted (the invariant tests run
// each new mechanism on all of them).
inline std::vector<std::filesystem::path> shipped_scenario_files() {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(
           std::filesystem::path(FLEETPICK_SOURCE_DIR) / "scenarios"))
    if (entry.path().extension() == ".yaml") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

// The invariants hold, and robot and picker state times add up to the
// headcount times the horizon.
inline void expect_state_times_add_up(const SimResult& r) {
  ASSERT_TRUE(check_invariants(r).ok()) << check_invariants(r).error().message;
  const int64_t horizon = r.horizon.count();
  EXPECT_EQ(std::accumulate(r.robot_state_ms.begin(), r.robot_state_ms.end(), int64_t{0}),
            r.robots * horizon);
  EXPECT_EQ(std::accumulate(r.picker_state_ms.begin(), r.picker_state_ms.end(), int64_t{0}),
            r.pickers * horizon);
}

}  // namespace fleetpick::sim::simtest
