// Kpis lookup: an unknown key is never read as 0.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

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

}  // namespace
}  // namespace fleetpick::sim
