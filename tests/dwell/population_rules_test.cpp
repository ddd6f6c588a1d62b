// The rules claim 4 / claim 6 list on their own (robot population, operator
// population) and the literal operator:robot ratio, on hand-built snapshots.
//
// Four candidate items stand 100 m apart (disjoint 10 m regions); each region
// gets a chosen number of robots and pickers as concrete points, so the counts
// must come out of region_stats(). The robot dwells at item 0.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "fleetpick/dwell/policy.h"

namespace fleetpick {
namespace {

struct RegionCounts {
  int robots = 0;
  int pickers = 0;
};

struct World {
  std::vector<PolicyItem> items;
  std::vector<Point2> robots, pickers, active;
  DwellSnapshot snapshot(Millis dwell) const {
    return DwellSnapshot{dwell, items, robots, pickers, active};
  }
};

// Item 0 at the origin, candidates 1..n at x = 100, 200, ...; each region
// about a candidate holds its counts, spread on a 1 m grid inside 10 m.
World make_world(std::span<const RegionCounts> regions) {
  World w;
  w.items.push_back(PolicyItem{0, {0, 0}, 300.0, 0});
  for (size_t i = 0; i < regions.size(); ++i) {
    const Point2 c{100.0 * double(i + 1), 0};
    w.items.push_back(PolicyItem{uint32_t(i + 1), c, 300.0, 0});
    for (int k = 0; k < regions[i].robots; ++k) w.robots.push_back({c.x + k % 5, c.y + 1 + k / 5});
    for (int k = 0; k < regions[i].pickers; ++k)
      w.pickers.push_back({c.x - k % 5, c.y - 1 - k / 5});
  }
  // Crowd the robot's own item: its region is never scored.
  for (int k = 0; k < 9; ++k) {
    w.robots.push_back({1, double(k)});
    w.pickers.push_back({-1, double(k)});
  }
  return w;
}

DwellPolicyDef def_for(NextItemRule rule) {
  DwellPolicyDef def;
  def.rule = rule;
  return def;
}

const Millis kLongDwell{120'000};

// The chosen index, from points and from counts (both paths must agree).
size_t chosen(NextItemRule rule, std::span<const RegionCounts> regions) {
  const World w = make_world(regions);
  const DwellPolicyDef def = def_for(rule);
  const DwellDecision d = decide(def, w.snapshot(kLongDwell));
  const auto* skip = std::get_if<SkipTo>(&d);
  if (skip == nullptr) {
    ADD_FAILURE() << "kept waiting under " << to_string(rule);
    return 0;
  }
  std::vector<RegionStats> stats;
  for (const RegionCounts& r : regions) stats.push_back(RegionStats{r.robots, r.pickers, 0, 300.0});
  EXPECT_EQ(decide_from_stats(def, w.snapshot(kLongDwell), stats), d) << to_string(rule);
  return skip->chosen;
}

TEST(PopulationRules, NamesAreAppendedAndRoundTrip) {
  for (auto [rule, name] : {std::pair{NextItemRule::kRobotPopulation, "robot_population"},
                            {NextItemRule::kOperatorPopulation, "operator_population"},
                            {NextItemRule::kLiteralRatio, "literal_ratio"},
                            {NextItemRule::kExpectedGain, "expected_gain"}}) {
    EXPECT_EQ(to_string(rule), name);
    const Result<NextItemRule> parsed = parse_next_item_rule(name);
    ASSERT_TRUE(parsed.ok()) << name;
    EXPECT_EQ(*parsed, rule);
  }
  // Existing values keep their places; the new ones follow.
  EXPECT_EQ(static_cast<int>(NextItemRule::kPopulationThenRatio), 6);
  EXPECT_EQ(static_cast<int>(NextItemRule::kRobotPopulation), 7);
  EXPECT_EQ(static_cast<int>(NextItemRule::kExpectedGain), 10);
  const Result<NextItemRule> bad = parse_next_item_rule("robots");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("operator_population"), std::string::npos);
  EXPECT_NE(bad.error().message.find("expected_gain"), std::string::npos);
}

TEST(PopulationRules, EachPopulationOnItsOwnPicksADifferentRegion) {
  // 1: most robots; 2: most pickers; 3: most people overall.
  const std::array<RegionCounts, 3> regions{{{4, 1}, {0, 3}, {3, 3}}};
  EXPECT_EQ(chosen(NextItemRule::kRobotPopulation, regions), 1u);
  EXPECT_EQ(chosen(NextItemRule::kOperatorPopulation, regions), 2u);
  EXPECT_EQ(chosen(NextItemRule::kPopulation, regions), 3u);
}

TEST(PopulationRules, PopulationTiesBreakBySequence) {
  const std::array<RegionCounts, 3> regions{{{1, 2}, {2, 2}, {2, 1}}};
  EXPECT_EQ(chosen(NextItemRule::kRobotPopulation, regions), 2u);     // 2 vs 3: first
  EXPECT_EQ(chosen(NextItemRule::kOperatorPopulation, regions), 1u);  // 1 vs 2: first
}

TEST(LiteralRatio, DiffersFromThePlusOneForm) {
  // Region 1: 1 robot, 3 pickers (3/1 = 3; +1 form 1.5).
  // Region 2: 0 robots, 1 picker (robot-free; +1 form 1).
  // Region 3: 3 robots, 5 pickers (5/3; +1 form 1.25).
  const std::array<RegionCounts, 3> regions{{{1, 3}, {0, 1}, {3, 5}}};
  EXPECT_EQ(chosen(NextItemRule::kPickerRobotRatio, regions), 1u);
  EXPECT_EQ(chosen(NextItemRule::kLiteralRatio, regions), 2u);
}

TEST(LiteralRatio, FiniteRatiosRankByValue) {
  const std::array<RegionCounts, 3> regions{{{4, 2}, {2, 3}, {3, 3}}};  // 0.5, 1.5, 1
  EXPECT_EQ(chosen(NextItemRule::kLiteralRatio, regions), 2u);
}

TEST(LiteralRatio, ZeroRobotsWithPickersRanksAboveAnyFiniteRatioMorePickersHigher) {
  const std::array<RegionCounts, 3> regions{{{1, 40}, {0, 2}, {0, 3}}};
  EXPECT_EQ(chosen(NextItemRule::kLiteralRatio, regions), 3u);
  const DwellPolicyDef def = def_for(NextItemRule::kLiteralRatio);
  const std::vector<RegionStats> stats{{1, 2'000'000'000, 0, 0}, {0, 1, 0, 0}};
  const std::vector<double> s = score_candidates(def, stats);
  EXPECT_GT(s[1], s[0]);
}

TEST(LiteralRatio, EmptyRegionRanksLowest) {
  // 0/0 below 0/5: an empty region promises no picker at all.
  const std::array<RegionCounts, 2> regions{{{0, 0}, {5, 0}}};
  EXPECT_EQ(chosen(NextItemRule::kLiteralRatio, regions), 2u);
  const std::vector<double> s = score_candidates(
      def_for(NextItemRule::kLiteralRatio), std::vector<RegionStats>{{0, 0, 0, 0}, {9, 1, 0, 0}});
  EXPECT_LT(s[0], s[1]);
}

TEST(LiteralRatio, TheValueItself) {
  EXPECT_DOUBLE_EQ((RegionStats{4, 2, 0, 0}.literal_ratio()), 0.5);
  EXPECT_TRUE(std::isinf(RegionStats{0, 2, 0, 0}.literal_ratio()));
  EXPECT_GT((RegionStats{0, 2, 0, 0}.literal_ratio()), 0);
  EXPECT_TRUE(std::isnan(RegionStats{0, 0, 0, 0}.literal_ratio()));
}

TEST(LiteralRatio, RerankAllOrdersByTheRatio) {
  const std::array<RegionCounts, 4> regions{
      {{4, 1}, {0, 0}, {1, 1}, {0, 2}}};  // .25, empty, 1, free
  const World w = make_world(regions);
  DwellPolicyDef def = def_for(NextItemRule::kLiteralRatio);
  def.resequence = Resequence::kRerankAll;
  const DwellDecision d = decide(def, w.snapshot(kLongDwell));
  ASSERT_TRUE(std::holds_alternative<SkipTo>(d));
  EXPECT_EQ(std::get<SkipTo>(d).new_sequence, (std::vector<size_t>{4, 3, 1, 2, 0}));
}

}  // namespace
}  // namespace fleetpick
