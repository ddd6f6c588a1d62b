// Shared helpers for simulator tests: small scenarios and a run wrapper.
#pragma once

#include <gtest/gtest.h>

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

}  // namespace fleetpick::sim::simtest
