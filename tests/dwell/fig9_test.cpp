// The FIG. 9 example of WO2020/160219A1 (¶0058-0062), rebuilt.
//
// Robot 18a dwells at item 730; its remaining sequence is 730, 731, 732, 733,
// 734. Regions of radius 10 m: 740 about 731, 742 about 732, 744 about 733,
// 746 about 734. The items stand 100 m apart on a line, so the circles are
// disjoint, and concrete robot / picker / active-location points are placed
// inside each circle (plus distractors outside every circle) so that
// region_stats() has to reproduce the counts from geometry.
//
// OUR READING OF THE TEXT (it is inconsistent):
// 1. Region names. ¶0058 says 740 is about 731, 742 about 732, 744 about 733,
//    746 about 734; ¶0059/¶0060 say "region 740 about item 732" and "about
//    item 733" twice. We follow ¶0058 (one region per item, in order).
// 2. The counts of ¶0059/¶0060 ("counts reading", kCounts below):
//      740: 4 robots, 2 operators (population 6), 1 active location (748)
//      742: 1 robot,  2 operators (population 3), 1 active location (750)
//      744: 4 robots, 1 operator  (population 5), 1 active location (752)
//      746: 3 robots, 2 operators (population 5), 3 active locations (754-758)
//    They agree with the stated ratios 2:4, 2:1, 1:4, 2:3 and with ¶0062
//    (731: six, 2:4; 733: five, 1:4; 732: three, 2:1).
// 3. The tie sentence of ¶0059 ("two regions 740 and 746, each with a total
//    population of six") contradicts the count of 746 (five). Its next
//    sentence then breaks that tie by ratio: "region 746, having a 2:3 ratio
//    as compared to the 2:4 ratio of region 740, may be selected". With whole
//    people, 746 can hold six AND beat 740 on the ratio only if the sixth
//    person is an operator: 3 robots, 3 operators. That is our "tie reading"
//    (kTie). Had the sixth been a robot (4 robots, 2 operators, the lead's
//    first suggestion, kTieExtraRobot) the ratios of 740 and 746 would be
//    equal and the ratio could not pick 734, contradicting the text.
// 4. "Selection by ratio picks 734" is an argument *between 740 and 746*
//    only: over all four regions the highest operator:robot ratio is 742's
//    (2:1 as stated; 2/2 = 1 under our pickers / (robots + 1)), so a pure
//    ratio rule picks 732 under every reading. We therefore test the text's
//    claim two ways: (a) the rule kPopulationThenRatio (population first,
//    ratio breaks ties; ¶0058 "or a combination of both") under the tie
//    reading, and (b) the plain ratio rule between the two candidates the text
//    compares, 731 and 734, under the counts reading (2/5 < 2/4). And we pin
//    down that the plain ratio over all four picks 732.
// 5. ¶0062's re-rank "734, 731 (six), 733 (five), 732 (three)" orders the
//    others by population after 734 was chosen. One score must do both in our
//    kRerankAll, and two rules do: kPopulationThenRatio under the tie reading,
//    and kWeighted with population + active locations (weights 1, 1) under
//    the counts reading (scores 746: 5/6 + 3/3 = 1.83, 740: 6/6 + 1/3 = 1.33,
//    744: 5/6 + 1/3 = 1.17, 742: 3/6 + 1/3 = 0.83). The skipped 730 goes last.
// 6. ¶0061's sequences (734, 731, 732, 733, 730 and 734, 730, 731, 732, 733)
//    follow the active-location choice of ¶0060, which picks 734 under both
//    readings.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <span>
#include <variant>
#include <vector>

#include "fleetpick/dwell/policy.h"

namespace fleetpick {
namespace {

constexpr double kSpacingM = 100.0;
constexpr double kRadiusM = 10.0;
// Free area within 10 m of each item; equal, as the text says "fixed size
// regions", so density ranks like population.
constexpr double kFreeAreaM2 = 150.0;

struct Counts {
  int robots = 0;
  int pickers = 0;
  int active = 0;
};
// Regions 740, 742, 744, 746 (about items 731..734).
using Fig9Counts = std::array<Counts, 4>;

constexpr Fig9Counts kCounts{{{4, 2, 1}, {1, 2, 1}, {4, 1, 1}, {3, 2, 3}}};
constexpr Fig9Counts kTie{{{4, 2, 1}, {1, 2, 1}, {4, 1, 1}, {3, 3, 3}}};
constexpr Fig9Counts kTieExtraRobot{{{4, 2, 1}, {1, 2, 1}, {4, 1, 1}, {4, 2, 3}}};

// Offsets from the item, inside its 10 m circle; some lie exactly on the
// circle (distance 10), which counts as inside.
constexpr std::array<Point2, 4> kRobotOffsets{{{1, 0}, {0, -3}, {6, 8}, {-10, 0}}};
constexpr std::array<Point2, 3> kPickerOffsets{{{0, 1}, {-5, 5}, {0, 10}}};
constexpr std::array<Point2, 3> kActiveOffsets{{{2, 2}, {-3, -4}, {8, -6}}};

struct World {
  std::vector<PolicyItem> items;  // 730, 731, 732, 733, 734 in sequence order
  std::vector<Point2> robots, pickers, active;

  DwellSnapshot snapshot(Millis dwell) const {
    return DwellSnapshot{dwell, items, robots, pickers, active};
  }
};

Point2 item_position(int i) { return {i * kSpacingM, 0.0}; }

World make_world(const Fig9Counts& counts) {
  World w;
  for (int i = 0; i < 5; ++i) {
    w.items.push_back(PolicyItem{static_cast<uint32_t>(730 + i), item_position(i), kFreeAreaM2, 0});
  }
  // Robot 18a's own surroundings: other robots near 730 and operator 50a "in
  // the next aisle". No candidate region contains them.
  w.robots.push_back({2, 3});
  w.robots.push_back({-4, 1});
  w.pickers.push_back({0, 14});
  for (int r = 0; r < 4; ++r) {
    const Point2 c = item_position(r + 1);
    const auto place = [&](std::vector<Point2>& into, int n, std::span<const Point2> offsets) {
      for (size_t k = 0; k < static_cast<size_t>(n) && k < offsets.size(); ++k) {
        into.push_back({c.x + offsets[k].x, c.y + offsets[k].y});
      }
    };
    place(w.robots, counts[r].robots, kRobotOffsets);
    place(w.pickers, counts[r].pickers, kPickerOffsets);
    place(w.active, counts[r].active, kActiveOffsets);
    // Distractors just outside the circle: 10.5 m and 12 m away.
    w.robots.push_back({c.x + 10.5, c.y});
    w.pickers.push_back({c.x, c.y - 12.0});
  }
  return w;
}

std::vector<RegionStats> stats_of(const Fig9Counts& counts) {
  std::vector<RegionStats> stats;
  for (const Counts& c : counts) stats.push_back({c.robots, c.pickers, c.active, kFreeAreaM2});
  return stats;
}

DwellPolicyDef fig9_def(NextItemRule rule, Resequence resequence) {
  DwellPolicyDef def;
  def.region_radius_m = kRadiusM;
  def.rule = rule;
  def.resequence = resequence;
  return def;
}

const Millis kLongDwell = Millis{120'000};  // past the 90 s default

// Decides from the placed points and from the counts directly; both must agree.
SkipTo decide_fig9(const DwellPolicyDef& def, const Fig9Counts& counts) {
  const World world = make_world(counts);
  const DwellDecision from_points = decide(def, world.snapshot(kLongDwell));
  const std::vector<RegionStats> stats = stats_of(counts);
  const DwellDecision from_counts = decide_from_stats(def, world.snapshot(kLongDwell), stats);
  EXPECT_EQ(from_points, from_counts);
  const SkipTo* skip = std::get_if<SkipTo>(&from_points);
  EXPECT_NE(skip, nullptr) << "expected a skip after 120 s";
  return skip ? *skip : SkipTo{};
}

uint32_t chosen_item(const SkipTo& skip) { return 730 + static_cast<uint32_t>(skip.chosen); }

std::vector<uint32_t> item_sequence(const SkipTo& skip) {
  std::vector<uint32_t> items;
  for (size_t i : skip.new_sequence) items.push_back(730 + static_cast<uint32_t>(i));
  return items;
}

TEST(Fig9, PlacedPointsReproduceTheCountsOfEachRegion) {
  for (const Fig9Counts& counts : {kCounts, kTie, kTieExtraRobot}) {
    const World w = make_world(counts);
    for (int r = 0; r < 4; ++r) {
      const RegionStats s = region_stats(w.items[r + 1].position, kRadiusM, kFreeAreaM2, w.robots,
                                         w.pickers, w.active);
      EXPECT_EQ(s.robots, counts[r].robots) << "region " << 740 + 2 * r;
      EXPECT_EQ(s.pickers, counts[r].pickers) << "region " << 740 + 2 * r;
      EXPECT_EQ(s.active_locations, counts[r].active) << "region " << 740 + 2 * r;
    }
  }
}

TEST(Fig9, CountsReadingGivesTheStatedPopulationsAndRatios) {
  const std::vector<RegionStats> s = stats_of(kCounts);
  EXPECT_EQ(s[0].population(), 6);
  EXPECT_EQ(s[1].population(), 3);
  EXPECT_EQ(s[2].population(), 5);
  EXPECT_EQ(s[3].population(), 5);
  // pickers / (robots + 1): 2/5, 2/2, 1/5, 2/4.
  EXPECT_DOUBLE_EQ(s[0].picker_robot_ratio(), 0.4);
  EXPECT_DOUBLE_EQ(s[1].picker_robot_ratio(), 1.0);
  EXPECT_DOUBLE_EQ(s[2].picker_robot_ratio(), 0.2);
  EXPECT_DOUBLE_EQ(s[3].picker_robot_ratio(), 0.5);
}

TEST(Fig9, PopulationTiesBetweenRegions740And746UnderTheTieReading) {
  for (const Fig9Counts& counts : {kTie, kTieExtraRobot}) {
    const DwellPolicyDef def = fig9_def(NextItemRule::kPopulation, Resequence::kSkippedLast);
    const std::vector<double> scores = score_candidates(def, stats_of(counts));
    ASSERT_EQ(scores.size(), 4u);
    EXPECT_EQ(scores[0], 6.0);        // 740 about 731
    EXPECT_EQ(scores[3], scores[0]);  // 746 about 734: the tie
    EXPECT_LT(scores[1], scores[0]);
    EXPECT_LT(scores[2], scores[0]);
    // The tie breaks towards the earlier item in the sequence: 731.
    EXPECT_EQ(chosen_item(decide_fig9(def, counts)), 731u);
  }
}

TEST(Fig9, PopulationTieBreaksBySequenceOrderNotByItem) {
  // Same world, but the current sequence lists 734 before 731: now 734 wins.
  const World w = make_world(kTie);
  const std::vector<PolicyItem> reordered{w.items[0], w.items[4], w.items[2], w.items[3],
                                          w.items[1]};
  const DwellSnapshot snap{kLongDwell, reordered, w.robots, w.pickers, w.active};
  const DwellDecision d =
      decide(fig9_def(NextItemRule::kPopulation, Resequence::kSkippedLast), snap);
  ASSERT_TRUE(std::holds_alternative<SkipTo>(d));
  EXPECT_EQ(reordered[std::get<SkipTo>(d).chosen].key, 734u);
}

TEST(Fig9, PopulationUnderTheCountsReadingPicks731Alone) {
  // With 746 at five (as counted) there is no tie: 740 leads with six.
  const DwellPolicyDef def = fig9_def(NextItemRule::kPopulation, Resequence::kSkippedLast);
  EXPECT_EQ(chosen_item(decide_fig9(def, kCounts)), 731u);
}

TEST(Fig9, RatioBreaksThePopulationTieAndPicks734) {
  // Reading 4(a): population first, then ratio (3/4 for 746 vs 2/5 for 740).
  const DwellPolicyDef def = fig9_def(NextItemRule::kPopulationThenRatio, Resequence::kSkippedLast);
  EXPECT_EQ(chosen_item(decide_fig9(def, kTie)), 734u);
}

TEST(Fig9, RatioBetween731And734PicksItem734UnderTheCountsReading) {
  // Reading 4(b): the two regions the text compares, with the counted 2:4
  // (740) and 2:3 (746): pickers / (robots + 1) gives 2/5 < 2/4.
  const World w = make_world(kCounts);
  const std::vector<PolicyItem> compared{w.items[0], w.items[1], w.items[4]};
  const DwellSnapshot snap{kLongDwell, compared, w.robots, w.pickers, w.active};
  const DwellDecision d =
      decide(fig9_def(NextItemRule::kPickerRobotRatio, Resequence::kSkippedLast), snap);
  ASSERT_TRUE(std::holds_alternative<SkipTo>(d));
  EXPECT_EQ(compared[std::get<SkipTo>(d).chosen].key, 734u);
}

TEST(Fig9, PlainRatioOverAllRegionsPicks732UnderEveryReading) {
  // 742 has the highest operator:robot ratio (2:1; 2/2 with the joining robot).
  for (const Fig9Counts& counts : {kCounts, kTie, kTieExtraRobot}) {
    const DwellPolicyDef def = fig9_def(NextItemRule::kPickerRobotRatio, Resequence::kSkippedLast);
    EXPECT_EQ(chosen_item(decide_fig9(def, counts)), 732u);
  }
}

TEST(Fig9, PopulationThenRatioTieStaysWithTheEarlierItemWhenRatiosAreEqual) {
  // Sixth person in 746 a robot: 740 and 746 tie on population and ratio.
  const DwellPolicyDef def = fig9_def(NextItemRule::kPopulationThenRatio, Resequence::kSkippedLast);
  const std::vector<double> scores = score_candidates(def, stats_of(kTieExtraRobot));
  EXPECT_EQ(scores[0], scores[3]);
  EXPECT_EQ(chosen_item(decide_fig9(def, kTieExtraRobot)), 731u);
}

TEST(Fig9, ActiveLocationsPick734) {
  for (const Fig9Counts& counts : {kCounts, kTie}) {
    const DwellPolicyDef def = fig9_def(NextItemRule::kActiveLocations, Resequence::kSkippedLast);
    EXPECT_EQ(chosen_item(decide_fig9(def, counts)), 734u);
  }
}

TEST(Fig9, Paragraph0061SkippedLast) {
  const DwellPolicyDef def = fig9_def(NextItemRule::kActiveLocations, Resequence::kSkippedLast);
  EXPECT_EQ(item_sequence(decide_fig9(def, kCounts)),
            (std::vector<uint32_t>{734, 731, 732, 733, 730}));
}

TEST(Fig9, Paragraph0061ReturnAfterChosen) {
  const DwellPolicyDef def =
      fig9_def(NextItemRule::kActiveLocations, Resequence::kReturnAfterChosen);
  EXPECT_EQ(item_sequence(decide_fig9(def, kCounts)),
            (std::vector<uint32_t>{734, 730, 731, 732, 733}));
}

TEST(Fig9, Paragraph0062RerankWithPopulationThenRatioUnderTheTieReading) {
  const DwellPolicyDef def = fig9_def(NextItemRule::kPopulationThenRatio, Resequence::kRerankAll);
  EXPECT_EQ(item_sequence(decide_fig9(def, kTie)),
            (std::vector<uint32_t>{734, 731, 733, 732, 730}));
}

TEST(Fig9, Paragraph0062RerankWithWeightedPopulationAndActiveLocations) {
  DwellPolicyDef def = fig9_def(NextItemRule::kWeighted, Resequence::kRerankAll);
  def.weights = RuleWeights{.population = 1, .density = 0, .ratio = 0, .active_locations = 1};
  EXPECT_EQ(item_sequence(decide_fig9(def, kCounts)),
            (std::vector<uint32_t>{734, 731, 733, 732, 730}));
}

TEST(Fig9, DefaultWeightsChoose734AndRerankByTheirOwnScore) {
  // Default weights (density, ratio, active locations at 1), counts reading:
  // 746: 5/6 + 0.5 + 1 = 2.33, 742: 0.5 + 1 + 1/3 = 1.83,
  // 740: 1 + 0.4 + 1/3 = 1.73, 744: 5/6 + 0.2 + 1/3 = 1.37.
  const DwellPolicyDef def = fig9_def(NextItemRule::kWeighted, Resequence::kRerankAll);
  EXPECT_EQ(item_sequence(decide_fig9(def, kCounts)),
            (std::vector<uint32_t>{734, 732, 731, 733, 730}));
}

TEST(Fig9, RerankByPopulationAloneDoesNotGiveParagraph0062) {
  // Why ¶0062 needs one of the two rules above: population alone puts 731
  // first (counts reading: 731, then 733 and 734 tied at five, then 732).
  const DwellPolicyDef def = fig9_def(NextItemRule::kPopulation, Resequence::kRerankAll);
  EXPECT_EQ(item_sequence(decide_fig9(def, kCounts)),
            (std::vector<uint32_t>{731, 733, 734, 732, 730}));
}

TEST(Fig9, RobotWaitsAtItem730BeforeTheMaximumDwell) {
  const World w = make_world(kCounts);
  const DwellPolicyDef def = fig9_def(NextItemRule::kActiveLocations, Resequence::kSkippedLast);
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, w.snapshot(Millis{89'999}))));
  EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, w.snapshot(Millis{90'000}))));
}

}  // namespace
}  // namespace fleetpick
