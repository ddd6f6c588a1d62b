#include "fleetpick/sim/compare.h"

#include <gtest/gtest.h>

#include <set>

#include "fleetpick/report/report_data.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

TEST(Compare, StandardVariantsAreBaselineAndEverySkipRule) {
  const auto variants = standard_policy_variants(DwellPolicyDef{});
  // The baseline, then one variant per rule of the dwell module, each once.
  ASSERT_EQ(variants.size(), 12u);
  EXPECT_EQ(variants[0].name, "baseline");
  EXPECT_FALSE(variants[0].policy.skipping_enabled);
  std::set<NextItemRule> rules;
  for (size_t i = 1; i < variants.size(); ++i) {
    EXPECT_TRUE(variants[i].policy.skipping_enabled);
    EXPECT_EQ(variants[i].name, to_string(variants[i].policy.rule));
    EXPECT_TRUE(rules.insert(variants[i].policy.rule).second) << variants[i].name;
  }
  EXPECT_TRUE(rules.count(NextItemRule::kExpectedGain));
  EXPECT_TRUE(rules.count(NextItemRule::kLiteralRatio));
}

TEST(Compare, ResultsDoNotDependOnThreadCount) {
  Scenario s = simtest::small_scenario();
  s.shift = Millis{3'600'000};
  s.pickers.count = 2;
  auto site = SiteModel::build(s);
  ASSERT_TRUE(site.ok());
  auto variants = standard_policy_variants(s.policy);
  variants.resize(3);
  auto one = compare_policies(s, **site, variants, 3, 1);
  auto two = compare_policies(s, **site, variants, 3, 2);
  ASSERT_TRUE(one.ok() && two.ok());
  const auto a = report::compare_report_data(s, **site, *one).dump();
  const auto b = report::compare_report_data(s, **site, *two).dump();
  EXPECT_EQ(a, b);
  // The baseline's difference to itself is zero; replications vary.
  for (const auto& d : one->policies[0].diff_vs_baseline) EXPECT_EQ(d.mean, 0.0);
  bool some_spread = false;
  for (const auto& k : one->policies[0].kpis) some_spread |= k.ci95 > 0;
  EXPECT_TRUE(some_spread);
}

TEST(Compare, MeanCiUsesStudentT) {
  const MeanCi m = mean_ci({1.0, 2.0, 3.0, 4.0, 5.0});
  EXPECT_DOUBLE_EQ(m.mean, 3.0);
  // sd = sqrt(2.5); t(0.975, 4) = 2.776
  EXPECT_NEAR(m.ci95, 2.776 * std::sqrt(2.5) / std::sqrt(5.0), 1e-9);
  EXPECT_EQ(mean_ci({7.0}).ci95, 0.0);
}

}  // namespace
}  // namespace fleetpick::sim
