#include "fleetpick/sim/compare.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <iostream>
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

// Several replications give intervals; one gives none, and the table says
// so instead of printing "± 0".
TEST(Compare, TheTableShowsIntervalsOnlyWithSeveralReplications) {
  Scenario s = simtest::small_scenario();
  s.shift = Millis{1'800'000};
  auto site = SiteModel::build(s);
  ASSERT_TRUE(site.ok());
  auto variants = standard_policy_variants(s.policy);
  variants.resize(2);
  auto one = compare_policies(s, **site, variants, 1, 1);
  ASSERT_TRUE(one.ok());
  const std::string single = compare_table(*one);
  EXPECT_EQ(single.find("±"), std::string::npos) << single;
  EXPECT_NE(single.find("1 replication per policy (no confidence interval"), std::string::npos)
      << single;
  auto two = compare_policies(s, **site, variants, 2, 1);
  ASSERT_TRUE(two.ok());
  const std::string several = compare_table(*two);
  EXPECT_NE(several.find("2 replications per policy, mean ± 95% CI"), std::string::npos) << several;
  EXPECT_NE(several.find(" ± "), std::string::npos);
  EXPECT_EQ(several.find("falls behind"), std::string::npos) << "the small site keeps up";
}

// As simulate warns of a run that falls behind, compare warns of the
// policies under which the site does: one robot for 240 orders/h.
TEST(Compare, TheTableWarnsOfPoliciesUnderWhichTheSiteFallsBehind) {
  Scenario s = simtest::small_scenario();
  s.shift = Millis{1'800'000};
  s.robots.count = 1;
  auto site = SiteModel::build(s);
  ASSERT_TRUE(site.ok());
  auto variants = standard_policy_variants(s.policy);
  variants.resize(2);
  auto r = compare_policies(s, **site, variants, 2, 1);
  ASSERT_TRUE(r.ok());
  const std::string table = compare_table(*r);
  EXPECT_NE(table.find(fmt::format("warning: the site falls behind its demand under {} (100 % of "
                                   "runs), {} (100 % of runs)",
                                   variants[0].name, variants[1].name)),
            std::string::npos)
      << table;
}

// Issue 10's acceptance on the default site: expected_gain is never
// significantly worse than never skipping, on units/h or on p95 order cycle
// (paired differences over common random numbers, 95 % CI).
TEST(Compare, ExpectedGainIsNeverSignificantlyWorseThanTheBaselineOnTheDefault) {
  const Scenario s = default_scenario();
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  std::vector<PolicyVariant> variants;
  for (const PolicyVariant& v : standard_policy_variants(s.policy))
    if (v.name == "baseline" ||
        (v.policy.skipping_enabled && v.policy.rule == NextItemRule::kExpectedGain))
      variants.push_back(v);
  ASSERT_EQ(variants.size(), 2u);
  ASSERT_EQ(variants[0].name, "baseline");
  auto result = compare_policies(s, **site, variants, 5, 2);
  ASSERT_TRUE(result.ok()) << result.error().message;
  const auto& defs = kpi_definitions();
  const auto at = [&](const std::string& key) {
    for (size_t i = 0; i < defs.size(); ++i)
      if (defs[i].key == key) return i;
    ADD_FAILURE() << "no KPI " << key;
    return size_t{0};
  };
  const PolicyOutcome& gain = result->policies[1];
  const MeanCi units = gain.diff_vs_baseline[at("units_per_hour")];
  const MeanCi cycle = gain.diff_vs_baseline[at("order_cycle_p95_s")];
  std::cout << "expected_gain - baseline on the default, 5 replications: units/h " << units.mean
            << " +- " << units.ci95 << ", p95 cycle " << cycle.mean << " +- " << cycle.ci95
            << " s\n";
  EXPECT_GE(units.mean + units.ci95, 0.0) << "units/h significantly lower";
  EXPECT_LE(cycle.mean - cycle.ci95, 0.0) << "p95 order cycle significantly longer";
  // The comparison is not empty: both ran the default's whole shift.
  EXPECT_GT(result->policies[0].kpis[at("units_per_hour")].mean, 1000.0);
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
