#include "fleetpick/sim/compare.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <set>

#include "fleetpick/report/report_data.h"
#include "fleetpick/sim/stats.h"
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

// A comparison made by hand: each replication of the baseline has the same
// KPI values (3,000 units/h, a 300 s mean and 600 s p95 order cycle, 50 s
// mean dwell, 10,000 visits, keeping up); a rule's paired differences over
// its replications have the given mean and sample standard deviation on the
// KPIs named, and are 0 elsewhere.
struct Spread {
  double mean = 0, sd = 0;
};
struct Figures {
  std::string name;
  std::vector<std::pair<std::string, Spread>> diffs;
  double skips = 100;
  double keeps_up = 1;
};

// n values with mean 0 and sample standard deviation 1.
std::vector<double> standardised(int n) {
  std::vector<double> z(static_cast<size_t>(n));
  const double a = n % 2 == 0 ? std::sqrt((n - 1.0) / n) : 1.0;
  for (int r = 0; r + (n % 2) < n; ++r) z[static_cast<size_t>(r)] = r % 2 == 0 ? a : -a;
  return z;  // odd n: the last is 0
}

CompareResult comparison(const std::vector<Figures>& rules, int replications = 10,
                         double visits = 10'000) {
  const size_t n = kpi_definitions().size();
  std::vector<double> base(n, 0.0);
  base[kpi_index("units_per_hour")] = 3000;
  base[kpi_index("order_cycle_mean_s")] = 300;
  base[kpi_index("order_cycle_p95_s")] = 600;
  base[kpi_index("dwell_mean_s")] = 50;
  base[kpi_index("visits")] = visits;
  base[kpi_index("keeps_up")] = 1;
  const std::vector<double> z = standardised(replications);
  const auto outcome = [&](const std::string& name, const Figures* f) {
    PolicyOutcome p;
    p.variant.name = name;
    for (int r = 0; r < replications; ++r) {
      Kpis k{base};
      if (f != nullptr) {
        k.values[kpi_index("skips")] = f->skips;
        k.values[kpi_index("keeps_up")] = f->keeps_up;
        for (const auto& [key, d] : f->diffs)
          k.values[kpi_index(key)] += d.mean + d.sd * z[static_cast<size_t>(r)];
      }
      p.replications.push_back(k);
    }
    for (size_t k = 0; k < n; ++k) {
      std::vector<double> values, diffs;
      for (int r = 0; r < replications; ++r) {
        values.push_back(p.replications[static_cast<size_t>(r)].values[k]);
        diffs.push_back(values.back() - base[k]);
      }
      p.kpis.push_back(mean_ci(values));
      p.diff_vs_baseline.push_back(mean_ci(diffs));
    }
    return p;
  };
  CompareResult r;
  r.replications = replications;
  r.policies.push_back(outcome("baseline", nullptr));
  for (const Figures& f : rules) r.policies.push_back(outcome(f.name, &f));
  return r;
}

// The simultaneous half-width of a difference with this sample standard
// deviation: Bonferroni over `comparisons`, `replications` paired values.
double simultaneous(double sd, size_t comparisons, int replications = 10) {
  return t_two_sided(1 - 0.05 / static_cast<double>(comparisons),
                     static_cast<size_t>(replications - 1)) *
         sd / std::sqrt(static_cast<double>(replications));
}

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}
// The answer, its notes and its command, as the CLI prints them.
std::string all_of(const SkipVerdict& v) {
  std::string out = v.text;
  for (const std::string& note : v.notes) out += "\n" + note;
  return out + "\n" + v.command;
}

TEST(SkipVerdict, ARuleThatGainsAndLosesNowherePays) {
  const auto r =
      comparison({{"ratio", {{"units_per_hour", {60, 10}}, {"order_cycle_mean_s", {-9, 2}}}},
                  {"population", {{"units_per_hour", {40, 10}}}},
                  {"density", {{"units_per_hour", {-90, 10}}}}});
  const SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kPays) << all_of(v);
  EXPECT_TRUE(
      has(v.text, "Yes, skipping pays here: 2 of 3 skip rules gain and lose on no outcome."))
      << all_of(v);
  // The largest relative gain in units/h leads, with its simultaneous
  // intervals (9 comparisons).
  EXPECT_TRUE(has(v.text, fmt::format("The most: ratio, with units/h +60.0 ± {:.1f} (+2.0 %) and "
                                      "mean order cycle -9.00 ± {:.2f} s (-3.0 %).",
                                      simultaneous(10, 9), simultaneous(2, 9))))
      << all_of(v);
  EXPECT_TRUE(has(v.text, "Also population.")) << all_of(v);
  EXPECT_TRUE(has(v.text, "density loses on some outcome")) << all_of(v);
  ASSERT_EQ(v.judgements.size(), 3u);
  EXPECT_EQ(v.judgements[0].gains,
            (std::vector<std::string>{"units_per_hour", "order_cycle_mean_s"}));
  EXPECT_TRUE(v.judgements[0].losses.empty());
  EXPECT_EQ(v.judgements[2].losses, std::vector<std::string>{"units_per_hour"});
  EXPECT_EQ(v.outcomes, (std::vector<std::string>{"units_per_hour", "order_cycle_mean_s",
                                                  "order_cycle_p95_s"}));
  EXPECT_TRUE(has(all_of(v), "over all 9 comparisons (Bonferroni: each at 99.44 %)")) << all_of(v);
  // ratio and population: +60 and +40, each ± about 12, cannot be ranked.
  EXPECT_TRUE(has(all_of(v), "ratio's and population's intervals on units/h overlap")) << all_of(v);
  // Saturated: no "keeps up with the demand" bound; 10 replications: no
  // warning about few.
  EXPECT_FALSE(has(all_of(v), "keeps up with the demand")) << all_of(v);
  EXPECT_FALSE(has(all_of(v), "replications an answer near the line")) << all_of(v);
}

TEST(SkipVerdict, AGainBoughtWithALossIsATradeOff) {
  const auto r =
      comparison({{"ratio", {{"units_per_hour", {60, 10}}, {"order_cycle_p95_s", {+30, 5}}}}});
  const SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kTradeOff) << all_of(v);
  EXPECT_TRUE(has(v.text, fmt::format("ratio gains units/h +60.0 ± {:.1f} (+2.0 %) but loses p95 "
                                      "order cycle +30.0 ± {:.1f} s (+5.0 %).",
                                      simultaneous(10, 3), simultaneous(5, 3))))
      << all_of(v);
}

TEST(SkipVerdict, RulesThatOnlyLoseCost) {
  const auto r = comparison({{"ratio", {{"units_per_hour", {-60, 10}}}},
                             {"density", {{"units_per_hour", {-120, 10}}}},
                             {"population", {}}});
  const SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kCosts) << all_of(v);
  EXPECT_TRUE(has(v.text, "No, skipping costs here: 2 of 3 skip rules lose")) << all_of(v);
  EXPECT_TRUE(has(v.text, "The most: density, with units/h -120 ± ")) << all_of(v);
  EXPECT_TRUE(has(v.text, "The other one makes no clear difference.")) << all_of(v);
  // Where skipping costs, a shorter maximum dwell is not suggested.
  EXPECT_TRUE(v.command.empty()) << all_of(v);
}

// A change under 1 % of the baseline counts for nothing, however sure; and
// one that the simultaneous interval cannot tell from 0 neither, although
// its own 95 % interval excludes 0 (the table would mark it).
TEST(SkipVerdict, ASmallOrUncertainChangeIsNoDifference) {
  const auto r = comparison({{"ratio", {{"units_per_hour", {29, 2}}}},     // 0.97 %: too small
                             {"density", {{"units_per_hour", {60, 60}}}},  // not sure at 9 at once
                             {"population", {{"units_per_hour", {30, 2}}}}});  // 1 %: counts
  SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  const MeanCi& alone = r.policies[2].diff_vs_baseline[kpi_index("units_per_hour")];
  ASSERT_GT(std::abs(alone.mean), alone.ci95) << "density's own 95 % interval excludes 0";
  EXPECT_EQ(v.answer, SkipAnswer::kPays) << all_of(v);
  EXPECT_TRUE(has(v.text, "1 of 3 skip rules gains")) << all_of(v);
  EXPECT_TRUE(v.judgements[0].gains.empty());
  EXPECT_TRUE(v.judgements[1].gains.empty());
  const auto none = comparison({{"ratio", {{"units_per_hour", {29, 2}}}}}, 3);
  v = skip_verdict(none, {false, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kNoClearDifference) << all_of(v);
  // "No clear difference" names the largest effect seen, not "no effect".
  EXPECT_TRUE(has(v.text, "over 3 paired replications")) << all_of(v);
  EXPECT_TRUE(has(v.text, "The largest seen: ratio, units/h +29.0 ± ")) << all_of(v);
  // What bounds it: demand-bound throughput (no rule moves units/h at
  // 95 %... here ratio does, so not), and few replications.
  EXPECT_FALSE(has(all_of(v), "none moves units/h")) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "With 3 replications an answer near the line can turn")) << all_of(v);
  // They are notes, apart from the answer.
  EXPECT_FALSE(has(v.text, "replications an answer")) << v.text;
  EXPECT_EQ(v.notes.front().rfind("A gain or loss is a paired difference", 0), 0u) << all_of(v);
  const auto flat = comparison({{"ratio", {}}}, 5);
  v = skip_verdict(flat, {false, Millis{60'000}});
  EXPECT_TRUE(has(all_of(v), "Every policy keeps up with the demand and none moves units/h"))
      << all_of(v);
}

TEST(SkipVerdict, ASiteThatFallsBehindIsSaidToBeUnderResourced) {
  const auto r = comparison({{"ratio", {{"units_per_hour", {60, 10}}}, 100, 0}});
  const SkipVerdict v = skip_verdict(r, {false, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kPays) << all_of(v);
  EXPECT_TRUE(has(v.text, "Yes, skipping pays here as the site is sized now:")) << all_of(v);
  EXPECT_TRUE(has(all_of(v),
                  "The site falls behind its demand under ratio (100 % of runs): those "
                  "figures are what an under-resourced site manages"))
      << all_of(v);
  EXPECT_TRUE(has(all_of(v), "Size it first (fleetpick size)")) << all_of(v);
  EXPECT_FALSE(has(all_of(v), "keeps up with the demand")) << all_of(v);
}

// One run in ten behind is a warning, not "as sized now".
TEST(SkipVerdict, ASiteThatFallsBehindNowAndThenIsNotCalledUnderSized) {
  const auto r = comparison({{"ratio", {{"units_per_hour", {60, 10}}}, 100, 0.9}});
  const SkipVerdict v = skip_verdict(r, {false, Millis{60'000}});
  EXPECT_TRUE(has(v.text, "Yes, skipping pays here: ")) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "under ratio (10 % of runs)")) << all_of(v);
}

// The leader is the one that gains most where gains count: a rule whose
// units/h moves by noise (+0.5, not a gain) does not lead one that cuts the
// order cycle by 10 %.
TEST(SkipVerdict, RulesAreRankedOnTheOutcomesThatCount) {
  const auto r =
      comparison({{"small", {{"units_per_hour", {0.5, 5}}, {"order_cycle_mean_s", {-6, 1}}}},
                  {"large", {{"units_per_hour", {0.3, 5}}, {"order_cycle_mean_s", {-30, 1}}}}});
  const SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kPays) << all_of(v);
  EXPECT_TRUE(has(v.text, "The most: large, with mean order cycle -30.0 ± ")) << all_of(v);
  EXPECT_FALSE(has(all_of(v), "intervals on units/h overlap")) << all_of(v);
}

TEST(SkipVerdict, RulesThatRunExactlyAsTheBaselineAreSaidToDoSo) {
  const auto r = comparison({{"ratio", {}, 0}, {"density", {}, 0}});
  const SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kNoClearDifference) << all_of(v);
  EXPECT_TRUE(has(v.text,
                  "No difference: over 10 paired replications every skip rule gave the "
                  "baseline's units/h and order cycle exactly."))
      << all_of(v);
}

TEST(SkipVerdict, RareSkipsPointToASweepOfShorterMaximumsOnTheSameSite) {
  auto r = comparison({{"ratio", {}, 40}});  // 0.4 % of 10,000 visits
  SkipVerdict v = skip_verdict(r, {false, Millis{90'000}, "--scenario 'my site.yaml' --set a=b"});
  EXPECT_EQ(v.answer, SkipAnswer::kNoClearDifference) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "Skips are rare (at most 40 a run, 0.4 % of visits)")) << all_of(v);
  EXPECT_TRUE(has(all_of(v), "policy.max_dwell (90 s)")) << all_of(v);
  EXPECT_EQ(v.command,
            "fleetpick sweep --scenario 'my site.yaml' --set a=b --grid policy.skipping=false,true "
            "--grid policy.max_dwell=25s,45s,90s -n 10 --objective order_cycle_mean_s:min");
  r = comparison({{"ratio", {}, 0}});
  v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_TRUE(has(all_of(v),
                  "No rule skipped at all: robots never waited past policy.max_dwell "
                  "(60 s)."))
      << all_of(v);
  // Saturated: the sweep maximises units/h.
  EXPECT_EQ(v.command,
            "fleetpick sweep --grid policy.skipping=false,true --grid "
            "policy.max_dwell=15s,30s,60s -n 10 --objective units_per_hour");
  // Hundreds of skips read as a count, not as 1.5e+02.
  r = comparison({{"ratio", {}, 150}}, 10, 20'000);
  v = skip_verdict(r, {true, Millis{90'000}});
  EXPECT_TRUE(has(all_of(v), "Skips are rare (at most 150 a run, 0.75 % of visits)")) << all_of(v);
  // An adaptive limit is not max_dwell: no max_dwell sweep then.
  v = skip_verdict(r, {true, Millis{90'000}, "", true});
  EXPECT_TRUE(has(all_of(v), "seldom wait past the adaptive limit")) << all_of(v);
  EXPECT_TRUE(v.command.empty()) << all_of(v);
  r = comparison({{"ratio", {}, 100}});  // 1 %: not rare
  v = skip_verdict(r, {true, Millis{90'000}});
  EXPECT_FALSE(has(all_of(v), "Skips are rare")) << all_of(v);
  EXPECT_TRUE(v.command.empty());
}

TEST(SkipVerdict, TheDwellCutIsReportedButNotJudged) {
  const auto r = comparison({{"ratio", {{"dwell_mean_s", {-15, 1}}}}});
  const SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kNoClearDifference) << all_of(v);
  EXPECT_TRUE(has(all_of(v), fmt::format("cut the mean robot dwell, by up to 15.0 ± {:.1f} s "
                                         "(30.0 %, ratio)",
                                         simultaneous(1, 3))))
      << all_of(v);
}

TEST(SkipVerdict, OneReplicationOrNoSkipRuleCannotTell) {
  auto r = comparison({{"ratio", {{"units_per_hour", {60, 0}}}}}, 1);
  SkipVerdict v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kCannotTell);
  EXPECT_TRUE(has(v.text, "Run with -n 5 or more")) << all_of(v);
  r = comparison({});
  v = skip_verdict(r, {true, Millis{60'000}});
  EXPECT_EQ(v.answer, SkipAnswer::kCannotTell);
  EXPECT_TRUE(has(v.text, "No skip rule was compared")) << all_of(v);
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
  EXPECT_EQ(data["skip_verdict"]["command"], v.command);
  EXPECT_EQ(data["skip_verdict"]["judgements"].size(), 4u);
}

// Against the printed tables (3 decimals) at 95 % and 90 %, and against the
// closed forms of 1 and 2 degrees of freedom at Bonferroni-like coverages.
TEST(StudentT, TwoSidedQuantilesMatchTablesAndClosedForms) {
  for (size_t df = 1; df <= 30; ++df) {
    EXPECT_NEAR(t_two_sided(0.95, df), t975(df), 6e-4) << df;
    EXPECT_NEAR(t_two_sided(0.90, df), t95(df), 6e-4) << df;
  }
  for (const double c : {0.5, 0.99, 1 - 0.05 / 33, 1 - 1e-6}) {
    EXPECT_NEAR(t_two_sided(c, 1), std::tan(std::numbers::pi * c / 2),
                1e-8 * std::tan(std::numbers::pi * c / 2))
        << c;
    EXPECT_NEAR(t_two_sided(c, 2), std::sqrt(2.0) * c / std::sqrt(1 - c * c),
                1e-8 * std::sqrt(2.0) * c / std::sqrt(1 - c * c))
        << c;
  }
  EXPECT_EQ(t_two_sided(0.95, 0), 0.0);
  // Wider for more intervals at once, and for fewer degrees of freedom.
  EXPECT_GT(t_two_sided(1 - 0.05 / 33, 4), t_two_sided(0.95, 4));
  EXPECT_GT(t_two_sided(1 - 0.05 / 33, 4), t_two_sided(1 - 0.05 / 33, 9));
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
