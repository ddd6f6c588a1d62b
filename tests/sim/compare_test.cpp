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

// A comparison made by hand: each policy's KPI means and paired
// differences as given, every other KPI 0 (the baseline keeps up, and
// makes 10,000 visits a run).
struct Figures {
  std::string name;
  std::vector<std::pair<std::string, MeanCi>> diffs;
  double skips = 100;
};
CompareResult comparison(const std::vector<Figures>& rules, int replications = 5) {
  CompareResult r;
  r.replications = replications;
  const size_t n = kpi_definitions().size();
  const auto outcome = [&](const std::string& name) {
    PolicyOutcome p;
    p.variant.name = name;
    p.kpis.assign(n, MeanCi{});
    p.diff_vs_baseline.assign(n, MeanCi{});
    p.kpis[kpi_index("units_per_hour")] = {3000, 50};
    p.kpis[kpi_index("order_cycle_mean_s")] = {300, 5};
    p.kpis[kpi_index("order_cycle_p95_s")] = {600, 10};
    p.kpis[kpi_index("dwell_mean_s")] = {50, 1};
    p.kpis[kpi_index("visits")] = {10'000, 10};
    p.kpis[kpi_index("keeps_up")] = {1, 0};
    return p;
  };
  r.policies.push_back(outcome("baseline"));
  for (const Figures& f : rules) {
    PolicyOutcome p = outcome(f.name);
    p.kpis[kpi_index("skips")] = {f.skips, 1};
    for (const auto& [key, d] : f.diffs) p.diff_vs_baseline[kpi_index(key)] = d;
    r.policies.push_back(std::move(p));
  }
  return r;
}

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}
// The answer and its notes, as the CLI prints them.
std::string all_of(const SkipVerdict& v) {
  std::string out = v.text;
  for (const std::string& note : v.notes) out += "\n" + note;
  return out;
}

TEST(SkipVerdict, ARuleThatGainsAndLosesNowherePays) {
  const auto r =
      comparison({{"ratio", {{"units_per_hour", {60, 20}}, {"order_cycle_mean_s", {-9, 4}}}},
                  {"population", {{"units_per_hour", {40, 20}}}},
                  {"density", {{"units_per_hour", {-90, 20}}}}});
  const SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kPays) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "Yes, skipping pays here: 2 of 3 skip rules")) << all_of(v);
  // The largest relative gain in units/h leads, with its figures.
  EXPECT_TRUE(has(v.text,
                  "The most: ratio, with units/h +60.0 ± 20.0 (+2.0 %) and mean order cycle "
                  "-9.00 ± 4.00 s (-3.0 %)."))
      << all_of(v);
  EXPECT_TRUE(has(all_of(v), "Also population.")) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "density loses on some outcome")) << all_of(v);
  ASSERT_EQ(v.judgements.size(), 3u);
  EXPECT_EQ(v.judgements[0].gains,
            (std::vector<std::string>{"units_per_hour", "order_cycle_mean_s"}));
  EXPECT_TRUE(v.judgements[0].losses.empty());
  EXPECT_EQ(v.judgements[2].losses, std::vector<std::string>{"units_per_hour"});
  EXPECT_EQ(v.outcomes, (std::vector<std::string>{"units_per_hour", "order_cycle_mean_s",
                                                  "order_cycle_p95_s"}));
  // Saturated: no "keeps up with the demand" bound.
  EXPECT_FALSE(has(all_of(v), "keeps up with the demand")) << all_of(v);
}

TEST(SkipVerdict, AGainBoughtWithALossIsATradeOff) {
  const auto r =
      comparison({{"ratio", {{"units_per_hour", {60, 20}}, {"order_cycle_p95_s", {+30, 10}}}}});
  const SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kTradeOff) << all_of(v);
  EXPECT_TRUE(has(v.text,
                  "ratio gains units/h +60.0 ± 20.0 (+2.0 %) but loses p95 order cycle "
                  "+30.0 ± 10.0 s (+5.0 %)."))
      << all_of(v);
}

TEST(SkipVerdict, RulesThatOnlyLoseCost) {
  const auto r = comparison({{"ratio", {{"units_per_hour", {-60, 20}}}},
                             {"density", {{"units_per_hour", {-120, 20}}}},
                             {"population", {}}});
  const SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kCosts) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "No, skipping costs here: 2 of 3 skip rules lose")) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "The most: density, with units/h -120 ± 20 (-4.0 %).")) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "The other one makes no clear difference.")) << all_of(v);
}

// An interval that excludes 0 is not enough: 33 intervals give about 1.6
// by chance, so a change under 1 % of the baseline counts for nothing.
TEST(SkipVerdict, ASmallOrUncertainChangeIsNoDifference) {
  const auto r = comparison({{"ratio", {{"units_per_hour", {29, 5}}}},         // 0.97 %: too small
                             {"density", {{"units_per_hour", {60, 61}}}},      // CI spans 0
                             {"population", {{"units_per_hour", {30, 5}}}}});  // 1 %: counts
  SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kPays) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "1 of 3 skip rules gain")) << all_of(v);
  EXPECT_TRUE(v.judgements[0].gains.empty());
  EXPECT_TRUE(v.judgements[1].gains.empty());
  const auto none = comparison({{"ratio", {{"units_per_hour", {29, 5}}}}}, 3);
  v = skip_verdict(none, {false, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kNoClearDifference) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "over 3 paired replications")) << all_of(v);
  // What bounds it: demand-bound throughput, and few replications.
  EXPECT_TRUE(has(all_of(v), "Every policy keeps up with the demand")) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "3 replications are few")) << all_of(v);
  // They are notes, apart from the answer.
  EXPECT_FALSE(has(v.text, "keeps up")) << v.text;
  EXPECT_EQ(v.notes.front().rfind("A gain or loss is a paired difference", 0), 0u) << all_of(v);
}

TEST(SkipVerdict, RareSkipsPointToAShorterMaximumDwell) {
  auto r = comparison({{"ratio", {}, 40}});  // 0.4 % of 10,000 visits
  SkipVerdict v = skip_verdict(r, {true, Millis{90'000}});
  EXPECT_TRUE(has(all_of(v), "Skips are rare (at most 40.0 a run, 0.40 % of visits)")) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "policy.max_dwell (90 s)")) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "--grid policy.max_dwell=25s,45s,90s")) << all_of(v);
  r = comparison({{"ratio", {}, 0}});
  v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_TRUE(has(all_of(v),
                  "No rule skipped at all: robots never waited past policy.max_dwell "
                  "(60 s). A shorter maximum gives skipping more to decide: fleetpick "
                  "sweep --grid policy.max_dwell=15s,30s,60s."))
      << all_of(v);
  r = comparison({{"ratio", {}, 100}});  // 1 %: not rare
  v = skip_verdict(r, {true, Millis{90'000}});
  EXPECT_FALSE(has(all_of(v), "Skips are rare")) << all_of(v);
}

TEST(SkipVerdict, TheDwellCutIsReportedButNotJudged) {
  const auto r = comparison({{"ratio", {{"dwell_mean_s", {-15, 1}}}}});
  const SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kNoClearDifference) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "cut the mean robot dwell, by up to 15.0 ± 1.0 s (30.0 %, ratio)"))
      << all_of(v);
}

TEST(SkipVerdict, OneReplicationOrNoSkipRuleCannotTell) {
  auto r = comparison({{"ratio", {{"units_per_hour", {60, 0}}}}}, 1);
  SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kCannotTell);
  EXPECT_TRUE(has(all_of(v), "Run with -n 5 or more")) << all_of(v);
  r = comparison({});
  v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kCannotTell);
  EXPECT_TRUE(has(all_of(v), "No skip rule was compared")) << all_of(v);
  EXPECT_EQ(to_string(SkipAnswer::kPays), "pays");
  EXPECT_EQ(to_string(SkipAnswer::kNoClearDifference), "no_clear_difference");
}

// End to end on a shipped site where the patent's rules win (zoned pickers:
// docs/dwell-policy.md), and the report data carries the same verdict.
TEST(SkipVerdict, ZonedPickersSayThatSkippingPays) {
  auto s = load_scenario_file(std::string(FLEETPICK_SOURCE_DIR) + "/scenarios/zoned-pickers.yaml");
  ASSERT_TRUE(s.ok()) << s.error().message;
  auto site = SiteModel::build(*s, 2);
  ASSERT_TRUE(site.ok());
  auto variants = standard_policy_variants(s->policy);
  variants.resize(5);  // baseline, next_in_sequence, population, density, ratio
  auto r = compare_policies(*s, **site, variants, 10, 2);
  ASSERT_TRUE(r.ok());
  const SkipVerdict v = skip_verdict(*r, {s->orders.saturation, s->policy.max_dwell});
  EXPECT_EQ(v.answer, SkipAnswer::kPays) << all_of(v);
  const auto data = report::compare_report_data(*s, **site, *r);
  EXPECT_EQ(data["skip_verdict"]["answer"], "pays");
  EXPECT_EQ(data["skip_verdict"]["text"], v.text);
  EXPECT_EQ(data["skip_verdict"]["notes"], v.notes);
  EXPECT_EQ(data["skip_verdict"]["judgements"].size(), 4u);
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
