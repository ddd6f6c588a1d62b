// Names, region statistics, validation and properties of the dwell policy.
#include "fleetpick/dwell/policy.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <variant>
#include <vector>

#include "fleetpick/core/rng.h"

namespace fleetpick {
namespace {

constexpr NextItemRule kAllRules[] = {
    NextItemRule::kNextInSequence,
    NextItemRule::kPopulation,
    NextItemRule::kDensity,
    NextItemRule::kPickerRobotRatio,
    NextItemRule::kActiveLocations,
    NextItemRule::kWeighted,
    NextItemRule::kPopulationThenRatio,
    NextItemRule::kRobotPopulation,
    NextItemRule::kOperatorPopulation,
    NextItemRule::kLiteralRatio,
};
constexpr Resequence kAllResequences[] = {Resequence::kSkippedLast, Resequence::kReturnAfterChosen,
                                          Resequence::kRerankAll};

// ---- names ----

TEST(DwellNames, RulesRoundTripThroughTheirNames) {
  for (NextItemRule rule : kAllRules) {
    const Result<NextItemRule> parsed = parse_next_item_rule(to_string(rule));
    ASSERT_TRUE(parsed.ok()) << to_string(rule);
    EXPECT_EQ(*parsed, rule);
  }
  for (Resequence r : kAllResequences) {
    const Result<Resequence> parsed = parse_resequence(to_string(r));
    ASSERT_TRUE(parsed.ok()) << to_string(r);
    EXPECT_EQ(*parsed, r);
  }
}

TEST(DwellNames, CanonicalSpellings) {
  EXPECT_EQ(to_string(NextItemRule::kNextInSequence), "next_in_sequence");
  EXPECT_EQ(to_string(NextItemRule::kPickerRobotRatio), "ratio");
  EXPECT_EQ(to_string(NextItemRule::kPopulationThenRatio), "population_then_ratio");
  EXPECT_EQ(to_string(Resequence::kReturnAfterChosen), "return_after_chosen");
}

TEST(DwellNames, PickerRobotRatioIsAnAliasOfRatio) {
  const Result<NextItemRule> parsed = parse_next_item_rule("picker_robot_ratio");
  ASSERT_TRUE(parsed.ok());
  EXPECT_EQ(*parsed, NextItemRule::kPickerRobotRatio);
}

TEST(DwellNames, BrokenRuleNamesAreRejectedListingTheAcceptedValues) {
  for (const char* bad : {"", "Population", "ratio ", " density", "weight", "pop", "7"}) {
    const Result<NextItemRule> parsed = parse_next_item_rule(bad);
    ASSERT_FALSE(parsed.ok()) << "'" << bad << "'";
    const std::string& msg = parsed.error().message;
    EXPECT_NE(msg.find(std::string("'") + bad + "'"), std::string::npos) << msg;
    for (const char* name :
         {"next_in_sequence", "population", "density", "ratio", "picker_robot_ratio",
          "active_locations", "weighted", "population_then_ratio"}) {
      EXPECT_NE(msg.find(name), std::string::npos) << msg << " lacks " << name;
    }
  }
}

TEST(DwellNames, BrokenResequenceNamesAreRejectedListingTheAcceptedValues) {
  for (const char* bad : {"", "skipped-last", "SKIPPED_LAST", "rerank", "last"}) {
    const Result<Resequence> parsed = parse_resequence(bad);
    ASSERT_FALSE(parsed.ok()) << "'" << bad << "'";
    const std::string& msg = parsed.error().message;
    for (const char* name : {"skipped_last", "return_after_chosen", "rerank_all"}) {
      EXPECT_NE(msg.find(name), std::string::npos) << msg << " lacks " << name;
    }
  }
}

// ---- region statistics ----

TEST(RegionStats, DensityIsPopulationPerSquareMetreAndZeroWithoutArea) {
  EXPECT_DOUBLE_EQ((RegionStats{3, 1, 0, 200.0}).density(), 0.02);
  EXPECT_EQ((RegionStats{3, 1, 0, 0.0}).density(), 0.0);
  EXPECT_EQ((RegionStats{3, 1, 0, -5.0}).density(), 0.0);
  EXPECT_EQ((RegionStats{3, 1, 0, std::nan("")}).density(), 0.0);
}

TEST(RegionStats, RatioCountsTheJoiningRobotSoZeroRobotsIsDefined) {
  EXPECT_DOUBLE_EQ((RegionStats{0, 2, 0, 1}).picker_robot_ratio(), 2.0);
  EXPECT_DOUBLE_EQ((RegionStats{0, 0, 0, 1}).picker_robot_ratio(), 0.0);
  EXPECT_DOUBLE_EQ((RegionStats{3, 2, 0, 1}).picker_robot_ratio(), 0.5);
  // Monotone: more pickers help, more robots hurt.
  EXPECT_GT((RegionStats{1, 3, 0, 1}).picker_robot_ratio(),
            (RegionStats{1, 2, 0, 1}).picker_robot_ratio());
  EXPECT_LT((RegionStats{2, 2, 0, 1}).picker_robot_ratio(),
            (RegionStats{1, 2, 0, 1}).picker_robot_ratio());
}

TEST(RegionStats, APointExactlyAtTheRadiusCounts) {
  const Point2 c{37.25, -12.5};
  const double r = 10.0;
  // Exactly representable points at distance 10 (3-4-5 and axis-aligned).
  const std::vector<Point2> on_circle{
      {c.x + 10, c.y}, {c.x, c.y - 10}, {c.x + 6, c.y + 8}, {c.x - 8, c.y - 6}};
  const RegionStats s = region_stats(c, r, 100.0, on_circle, on_circle, on_circle);
  EXPECT_EQ(s.robots, 4);
  EXPECT_EQ(s.pickers, 4);
  EXPECT_EQ(s.active_locations, 4);
  EXPECT_EQ(s.free_area_m2, 100.0);
  // Rounding in the coordinates must not push a point on the circle out.
  const Point2 c2{0.1, 0.2};
  const std::vector<Point2> rounded{{c2.x + r * std::cos(0.7), c2.y + r * std::sin(0.7)}};
  EXPECT_EQ(region_stats(c2, r, 0, rounded, {}, {}).robots, 1);
}

TEST(RegionStats, APointJustOutsideTheRadiusDoesNotCount) {
  const Point2 c{5, 5};
  const std::vector<Point2> outside{
      {c.x + 10.000001, c.y}, {c.x, c.y + 10.001}, {c.x + 8, c.y + 7}};
  const RegionStats s = region_stats(c, 10.0, 0, outside, outside, outside);
  EXPECT_EQ(s.robots, 0);
  EXPECT_EQ(s.pickers, 0);
  EXPECT_EQ(s.active_locations, 0);
}

TEST(RegionStats, CountsEachKindSeparately) {
  const Point2 c{0, 0};
  const std::vector<Point2> robots{{1, 1}, {2, 2}, {30, 0}};
  const std::vector<Point2> pickers{{0, 5}};
  const std::vector<Point2> active{{-1, 0}, {0, -1}, {3, 3}, {100, 100}};
  const RegionStats s = region_stats(c, 10.0, 50.0, robots, pickers, active);
  EXPECT_EQ(s.robots, 2);
  EXPECT_EQ(s.pickers, 1);
  EXPECT_EQ(s.active_locations, 3);
  EXPECT_EQ(s.population(), 3);
}

TEST(RegionStats, NegativeRadiusHoldsNothing) {
  const std::vector<Point2> here{{0, 0}};
  EXPECT_EQ(region_stats({0, 0}, -1.0, 0, here, here, here).robots, 0);
}

// ---- scores ----

TEST(Scores, WeightedNormalisesEachCriterionByItsMaximum) {
  DwellPolicyDef def;
  def.rule = NextItemRule::kWeighted;
  def.weights = RuleWeights{.population = 2, .density = 0, .ratio = 1, .active_locations = 4};
  // Populations 4, 2; ratios 1/3, 2/1; active 0, 0 (criterion skipped).
  const std::vector<RegionStats> stats{{2, 2, 0, 10}, {0, 2, 0, 10}};
  const std::vector<double> s = score_candidates(def, stats);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_DOUBLE_EQ(s[0], 2 * 4.0 / 4 + 1 * (2.0 / 3) / 2);
  EXPECT_DOUBLE_EQ(s[1], 2 * 2.0 / 4 + 1 * 2.0 / 2);
}

TEST(Scores, WeightedWithAllCriteriaZeroScoresZero) {
  DwellPolicyDef def;
  def.rule = NextItemRule::kWeighted;
  const std::vector<RegionStats> stats{{0, 0, 0, 0}, {0, 0, 0, 10}};
  for (double s : score_candidates(def, stats)) EXPECT_EQ(s, 0.0);
}

TEST(Scores, PopulationThenRatioIsLexicographic) {
  DwellPolicyDef def;
  def.rule = NextItemRule::kPopulationThenRatio;
  // One more person beats any ratio; at equal population more pickers win.
  const std::vector<RegionStats> stats{{0, 9, 0, 1}, {10, 0, 0, 1}, {5, 5, 0, 1}, {9, 1, 0, 1}};
  const std::vector<double> s = score_candidates(def, stats);
  EXPECT_GT(s[1], s[0]);
  EXPECT_GT(s[2], s[3]);
  EXPECT_GT(s[3], s[1]);
}

TEST(Scores, DensityPrefersTheSmallerFreeAreaAtEqualPopulation) {
  DwellPolicyDef def;
  def.rule = NextItemRule::kDensity;
  const std::vector<RegionStats> stats{{2, 2, 0, 300}, {2, 2, 0, 100}, {2, 2, 0, 0}};
  const std::vector<double> s = score_candidates(def, stats);
  EXPECT_GT(s[1], s[0]);
  EXPECT_EQ(s[2], 0.0);
}

// ---- validation ----

TEST(Validate, DefaultsAreValid) { EXPECT_TRUE(validate(DwellPolicyDef{}).ok()); }

TEST(Validate, DefaultMaxDwellLiesInThePatentRange) {
  // ¶0055: "between one and five minutes".
  EXPECT_GE(DwellPolicyDef{}.max_dwell, Millis{60'000});
  EXPECT_LE(DwellPolicyDef{}.max_dwell, Millis{300'000});
}

TEST(Validate, BadFieldsAreNamed) {
  const auto message_of = [](const DwellPolicyDef& def) {
    const Status s = validate(def);
    return s.ok() ? std::string("ok") : s.error().message;
  };
  DwellPolicyDef d;
  d.max_dwell = Millis{-1};
  EXPECT_NE(message_of(d).find("max_dwell"), std::string::npos);
  d = {};
  d.region_radius_m = 0;
  EXPECT_NE(message_of(d).find("radius: expected"), std::string::npos);
  d.region_radius_m = std::numeric_limits<double>::infinity();
  EXPECT_NE(message_of(d).find("radius: expected"), std::string::npos);
  d = {};
  d.weights.ratio = -1;
  EXPECT_NE(message_of(d).find("weights.ratio"), std::string::npos);
  d = {};
  d.weights.density = std::nan("");
  EXPECT_NE(message_of(d).find("weights.density"), std::string::npos);
  d = {};
  d.rule = NextItemRule::kWeighted;
  d.weights = RuleWeights{0, 0, 0, 0};
  EXPECT_NE(message_of(d).find("weights"), std::string::npos);
  d.rule = NextItemRule::kPopulation;  // all-zero weights are harmless if unused
  EXPECT_EQ(message_of(d), "ok");
  d = {};
  d.max_skips_per_item = -2;
  EXPECT_NE(message_of(d).find("max_skips_per_item"), std::string::npos);
}

// ---- properties over generated snapshots ----

struct Scene {
  std::vector<PolicyItem> remaining;
  std::vector<Point2> robots, pickers, active;
  DwellSnapshot snapshot(Millis dwell) const {
    return DwellSnapshot{dwell, remaining, robots, pickers, active};
  }
};

// Points on a coarse grid so that ties between regions actually occur.
Scene random_scene(uint64_t seed, size_t n_items, int n_points) {
  Rng rng(seed);
  const auto point = [&] {
    return Point2{static_cast<double>(rng.uniform_int(0, 12)) * 5.0,
                  static_cast<double>(rng.uniform_int(0, 6)) * 5.0};
  };
  Scene s;
  for (size_t i = 0; i < n_items; ++i) {
    s.remaining.push_back(PolicyItem{static_cast<uint32_t>(1000 + i), point(),
                                     static_cast<double>(rng.uniform_int(0, 3)) * 100.0,
                                     static_cast<int>(rng.uniform_int(0, 2))});
  }
  for (int i = 0; i < n_points; ++i) s.robots.push_back(point());
  for (int i = 0; i < n_points / 3; ++i) s.pickers.push_back(point());
  for (int i = 0; i < n_points; ++i) s.active.push_back(point());
  return s;
}

DwellPolicyDef def_for(NextItemRule rule, Resequence resequence) {
  DwellPolicyDef def;
  def.rule = rule;
  def.resequence = resequence;
  def.weights = RuleWeights{.population = 0.5, .density = 1, .ratio = 2, .active_locations = 1};
  // The scenes skip items up to twice; these properties are about the rules,
  // the skip limit has its own tests.
  def.max_skips_per_item = 0;
  return def;
}

std::vector<RegionStats> stats_for(const DwellPolicyDef& def, const Scene& s) {
  std::vector<RegionStats> stats;
  for (size_t i = 1; i < s.remaining.size(); ++i) {
    stats.push_back(region_stats(s.remaining[i].position, def.region_radius_m,
                                 s.remaining[i].region_free_area_m2, s.robots, s.pickers,
                                 s.active));
  }
  return stats;
}

const Millis kPastMax = Millis{600'000};

TEST(DwellProperties, SkipsAreValidPermutationsThatMatchTheResequenceRule) {
  int skips = 0;
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    // 2..79 items: includes sizes past the 64-item inline scratch.
    const size_t n = 2 + static_cast<size_t>(splitmix64(seed) % 78);
    const Scene scene = random_scene(seed, n, 60);
    for (NextItemRule rule : kAllRules) {
      for (Resequence reseq : kAllResequences) {
        const DwellPolicyDef def = def_for(rule, reseq);
        const DwellDecision d = decide(def, scene.snapshot(kPastMax));
        ASSERT_TRUE(std::holds_alternative<SkipTo>(d));
        const SkipTo& skip = std::get<SkipTo>(d);
        ++skips;
        const std::vector<size_t>& seq = skip.new_sequence;
        ASSERT_EQ(seq.size(), n);
        std::vector<size_t> sorted = seq;
        std::sort(sorted.begin(), sorted.end());
        std::vector<size_t> iota(n);
        std::iota(iota.begin(), iota.end(), size_t{0});
        EXPECT_EQ(sorted, iota) << "not a permutation, seed " << seed;
        EXPECT_NE(skip.chosen, 0u);
        EXPECT_EQ(seq.front(), skip.chosen);

        // The chosen item has the best score; earlier items score strictly less.
        const std::vector<double> scores = score_candidates(def, stats_for(def, scene));
        const double best = *std::max_element(scores.begin(), scores.end());
        EXPECT_EQ(scores[skip.chosen - 1], best);
        for (size_t i = 1; i < skip.chosen; ++i) EXPECT_LT(scores[i - 1], best);

        if (reseq == Resequence::kReturnAfterChosen) {
          EXPECT_EQ(seq[1], 0u);  // n >= 2 here
        } else {
          EXPECT_EQ(seq.back(), 0u);
        }
        // The others: in sequence order, or by descending score then sequence.
        const auto first = seq.begin() + (reseq == Resequence::kReturnAfterChosen ? 2 : 1);
        const auto last = seq.end() - (reseq == Resequence::kReturnAfterChosen ? 0 : 1);
        for (auto it = first; it != last && it + 1 != last; ++it) {
          if (reseq == Resequence::kRerankAll) {
            const double a = scores[*it - 1], b = scores[*(it + 1) - 1];
            EXPECT_TRUE(a > b || (a == b && *it < *(it + 1)));
          } else {
            EXPECT_LT(*it, *(it + 1));
          }
        }
      }
    }
  }
  EXPECT_EQ(skips, 40 * 10 * 3);
}

TEST(DwellProperties, NextInSequenceChoosesTheNextItem) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Scene scene = random_scene(seed, 6, 30);
    for (Resequence reseq : kAllResequences) {
      const DwellDecision d =
          decide(def_for(NextItemRule::kNextInSequence, reseq), scene.snapshot(kPastMax));
      ASSERT_TRUE(std::holds_alternative<SkipTo>(d));
      EXPECT_EQ(std::get<SkipTo>(d).chosen, 1u);
    }
  }
}

TEST(DwellProperties, BaselineNeverSkips) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Scene scene = random_scene(seed, 8, 40);
    for (NextItemRule rule : kAllRules) {
      DwellPolicyDef def = def_for(rule, Resequence::kSkippedLast);
      def.skipping_enabled = false;
      for (Millis dwell : {Millis{0}, def.max_dwell, Millis{86'400'000}}) {
        EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, scene.snapshot(dwell))));
        EXPECT_TRUE(std::holds_alternative<KeepWaiting>(
            decide_from_stats(def, scene.snapshot(dwell), stats_for(def, scene))));
      }
    }
  }
}

TEST(DwellProperties, DwellBelowTheMaximumKeepsWaitingAndAtTheMaximumSkips) {
  const Scene scene = random_scene(7, 8, 40);
  for (Millis max : {Millis{60'000}, Millis{90'000}, Millis{300'000}}) {
    DwellPolicyDef def = def_for(NextItemRule::kPopulation, Resequence::kSkippedLast);
    def.max_dwell = max;
    for (Millis dwell : {Millis{0}, max / 2, max - Millis{1}}) {
      EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, scene.snapshot(dwell))));
    }
    EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(max))));
    EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(max + Millis{1}))));
  }
}

TEST(DwellProperties, ASingleRemainingItemKeepsWaiting) {
  // ¶0065: nothing else to go to, so wait until served.
  Scene scene = random_scene(3, 1, 40);
  for (NextItemRule rule : kAllRules) {
    const DwellPolicyDef def = def_for(rule, Resequence::kSkippedLast);
    EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, scene.snapshot(kPastMax))));
    EXPECT_TRUE(
        std::holds_alternative<KeepWaiting>(decide_from_stats(def, scene.snapshot(kPastMax), {})));
  }
  scene.remaining.clear();
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(
      def_for(NextItemRule::kPopulation, Resequence::kSkippedLast), scene.snapshot(kPastMax))));
}

TEST(DwellProperties, MaxSkipsPerItemIsRespected) {
  Scene scene = random_scene(11, 5, 40);
  DwellPolicyDef def = def_for(NextItemRule::kActiveLocations, Resequence::kSkippedLast);
  def.max_skips_per_item = 2;
  for (int skipped : {0, 1}) {
    scene.remaining[0].times_skipped = skipped;
    EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(kPastMax))));
  }
  for (int skipped : {2, 3}) {
    scene.remaining[0].times_skipped = skipped;
    EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, scene.snapshot(kPastMax))));
  }
  // Only the current item's count matters, and 0 means no limit.
  scene.remaining[0].times_skipped = 0;
  for (size_t i = 1; i < scene.remaining.size(); ++i) scene.remaining[i].times_skipped = 9;
  EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(kPastMax))));
  def.max_skips_per_item = 0;
  scene.remaining[0].times_skipped = 1000;
  EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(kPastMax))));
}

TEST(DwellProperties, DeterministicAndEqualToTheStatsPath) {
  for (uint64_t seed = 100; seed < 130; ++seed) {
    const Scene a = random_scene(seed, 12, 80);
    const Scene b = random_scene(seed, 12, 80);  // rebuilt: separate memory, same values
    for (NextItemRule rule : kAllRules) {
      for (Resequence reseq : kAllResequences) {
        const DwellPolicyDef def = def_for(rule, reseq);
        const DwellDecision first = decide(def, a.snapshot(kPastMax));
        EXPECT_EQ(first, decide(def, a.snapshot(kPastMax)));
        EXPECT_EQ(first, decide(def, b.snapshot(kPastMax)));
        EXPECT_EQ(first, decide_from_stats(def, a.snapshot(kPastMax), stats_for(def, a)));
      }
    }
  }
}

TEST(DwellProperties, TheDecidingRobotsOwnItemRegionIsNotScored) {
  // Crowding remaining[0] must not change the choice among the others.
  Scene scene = random_scene(21, 6, 30);
  const DwellPolicyDef def = def_for(NextItemRule::kPopulation, Resequence::kRerankAll);
  const DwellDecision before = decide(def, scene.snapshot(kPastMax));
  scene.remaining[0].position = {1000, 1000};
  for (int i = 0; i < 50; ++i) scene.pickers.push_back({1000, 1000});
  EXPECT_EQ(decide(def, scene.snapshot(kPastMax)), before);
}

}  // namespace
}  // namespace fleetpick
