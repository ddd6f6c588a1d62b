// The expected_gain rule on hand-built snapshots.
//
// The robot dwells at item 0 = (0, 0); candidates: item 1 at (10, 0), item 2
// at (40, 0), driving distances 10 m and 40 m. Picker A stands at (45, 0),
// free now, walking 1 m/s. Expected waits (Manhattan walk / speed):
//   here: 45 s; at item 1: 35 s; at item 2: 5 s.
// Detour = out-and-back = 2 * travel / robot speed. At 4 m/s: 5 s and 20 s,
// gains 45 - (5 + 35) = 5 s and 45 - (20 + 5) = 20 s: skip to item 2.
// At 1 m/s: 20 s and 80 s, gains -10 s and -40 s: keep waiting.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <variant>
#include <vector>

#include "fleetpick/dwell/policy.h"

namespace fleetpick {
namespace {

struct GainScene {
  std::vector<PolicyItem> items{PolicyItem{0, {0, 0}, 200, 0}, PolicyItem{1, {10, 0}, 200, 0},
                                PolicyItem{2, {40, 0}, 200, 0}};
  std::vector<Point2> robots;
  std::vector<PickerState> picker_states{PickerState{{45, 0}, Millis{0}, 1.0}};
  std::vector<Point2> picker_points{{45, 0}};
  std::vector<Point2> active;
  std::vector<double> travel{0, 10, 40};
  double robot_speed = 4.0;
  Millis service{10'000};
  std::optional<Millis> eta;
  std::optional<std::vector<WaitingRobot>> waiting;  // nullopt: the legacy queue
  std::vector<double> legs;  // DwellSnapshot::tour_legs_m; empty: the out-and-back

  // The legs of a tour along the x axis (every item is on it) that ends at x = end_x.
  void tour_along_x(double end_x) {
    legs.clear();
    for (const PolicyItem& from : items) {
      for (const PolicyItem& to : items) legs.push_back(std::abs(from.position.x - to.position.x));
      legs.push_back(std::abs(from.position.x - end_x));
    }
  }

  DwellSnapshot snapshot(Millis dwell) const {
    DwellSnapshot s{dwell, items, robots, picker_points, active};
    s.picker_eta = eta;
    if (waiting) s.waiting_robots = std::span<const WaitingRobot>(*waiting);
    s.picker_states = picker_states;
    s.travel_m = travel;
    s.tour_legs_m = legs;
    s.robot_speed_mps = robot_speed;
    s.mean_service_time = service;
    return s;
  }
};

DwellPolicyDef gain_def() {
  DwellPolicyDef def;
  def.rule = NextItemRule::kExpectedGain;
  return def;
}

const Millis kPast{120'000};

size_t chosen_of(const DwellDecision& d) {
  const auto* skip = std::get_if<SkipTo>(&d);
  if (skip == nullptr) {
    ADD_FAILURE() << "kept waiting";
    return 0;
  }
  return skip->chosen;
}

std::vector<RegionStats> stats_of(const DwellPolicyDef& def, const GainScene& g) {
  std::vector<RegionStats> stats;
  for (size_t i = 1; i < g.items.size(); ++i) {
    stats.push_back(region_stats(g.items[i].position, def.region_radius_m,
                                 g.items[i].region_free_area_m2, g.robots, g.picker_points,
                                 g.active));
  }
  return stats;
}

TEST(ExpectedPickerWait, ManhattanWalkPlusTimeUntilFree) {
  const std::vector<PickerState> pickers{PickerState{{3, 4}, Millis{0}, 1.0},
                                         PickerState{{1, 0}, Millis{20'000}, 1.0}};
  // 7 m at 1 m/s (not the 5 m straight line) vs 20 s + 1 m.
  EXPECT_DOUBLE_EQ(expected_picker_wait_ms({0, 0}, pickers), 7'000.0);
  EXPECT_DOUBLE_EQ(expected_picker_wait_ms({1, 0}, pickers), 6'000.0);
  const std::vector<PickerState> fast{PickerState{{3, 4}, Millis{2'000}, 2.0}};
  EXPECT_DOUBLE_EQ(expected_picker_wait_ms({0, 0}, fast), 5'500.0);
}

TEST(ExpectedPickerWait, PickersThatCannotWalkOnlyServeWhereTheyStand) {
  const std::vector<PickerState> still{PickerState{{5, 5}, Millis{3'000}, 0.0}};
  EXPECT_TRUE(std::isinf(expected_picker_wait_ms({0, 0}, still)));
  EXPECT_DOUBLE_EQ(expected_picker_wait_ms({5, 5}, still), 3'000.0);
  EXPECT_TRUE(std::isinf(expected_picker_wait_ms({0, 0}, {})));
}

TEST(ExpectedGain, SkipsToTheLargestGain) {
  const GainScene g;
  const DwellPolicyDef def = gain_def();
  const DwellDecision d = decide(def, g.snapshot(kPast));
  EXPECT_EQ(chosen_of(d), 2u);
  EXPECT_EQ(decide_from_stats(def, g.snapshot(kPast), stats_of(def, g)), d);
}

TEST(ExpectedGain, RerankAllOrdersTheRestByGain) {
  GainScene g;
  g.items.push_back(PolicyItem{3, {25, 0}, 200, 0});  // wait 20 s, detour 12.5 s: gain 12.5 s
  g.travel.push_back(25);
  DwellPolicyDef def = gain_def();
  def.resequence = Resequence::kRerankAll;
  const DwellDecision d = decide(def, g.snapshot(kPast));
  ASSERT_TRUE(std::holds_alternative<SkipTo>(d));
  EXPECT_EQ(std::get<SkipTo>(d).new_sequence, (std::vector<size_t>{2, 3, 1, 0}));
}

TEST(ExpectedGain, WaitsWhenTheDetourOutweighsTheGain) {
  GainScene g;
  g.robot_speed = 1.0;  // detours 20 s and 80 s
  const DwellPolicyDef def = gain_def();
  const DwellDecision d = decide(def, g.snapshot(kPast));
  ASSERT_TRUE(std::holds_alternative<KeepWaiting>(d));
  EXPECT_EQ(std::get<KeepWaiting>(d).recheck_after, def.recheck_interval);
}

TEST(ExpectedGain, AZeroGainIsNoReasonToSkip) {
  GainScene g;
  g.robot_speed = 2.0;  // detours 10 s and 40 s: gains exactly 0 and 0
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(gain_def(), g.snapshot(kPast))));
}

TEST(ExpectedGain, RobotsQueuedAtTheCandidateCount) {
  GainScene g;
  // Two robots in item 2's region, one picker there: 2 * 10 s queue ahead,
  // gain 20 - 20 = 0; item 1's gain of 5 s wins.
  g.robots = {{40, 2}, {38, 0}};
  EXPECT_EQ(chosen_of(decide(gain_def(), g.snapshot(kPast))), 1u);
}

TEST(ExpectedGain, ABusyPickerIsFurtherAway) {
  GainScene g;
  // A is busy for 100 s; B at (0, 30) is free: here 30 s, item 1 40 s, item 2 70 s.
  g.picker_states = {PickerState{{45, 0}, Millis{100'000}, 1.0},
                     PickerState{{0, 30}, Millis{0}, 1.0}};
  g.picker_points = {{45, 0}, {0, 30}};
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(gain_def(), g.snapshot(kPast))));
}

TEST(ExpectedGain, APickerEnRoute) {
  GainScene g;
  DwellPolicyDef def = gain_def();
  // By default the robot waits for a dispatched picker, however positive the gain.
  g.eta = Millis{45'000};
  EXPECT_EQ(std::get<KeepWaiting>(decide(def, g.snapshot(kPast))).recheck_after,
            def.recheck_interval);
  // Allowed to leave a slow picker: the ETA is the wait here (45 s): skip to 2.
  def.skip_if_picker_en_route = true;
  def.en_route_eta_threshold = Millis{30'000};
  EXPECT_EQ(chosen_of(decide(def, g.snapshot(kPast))), 2u);
  // A picker within the threshold is waited for.
  g.eta = Millis{25'000};
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, g.snapshot(kPast))));
  // Past the threshold but arriving soon: the gain itself says wait
  // (12 s here < 20 s + 5 s at item 2), although picker A, 45 m away, would
  // make staying look worse.
  def.en_route_eta_threshold = Millis{5'000};
  g.eta = Millis{12'000};
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, g.snapshot(kPast))));
}

TEST(ExpectedGain, WithoutItsInputsItNeverSkips) {
  const DwellPolicyDef def = gain_def();
  const auto waits = [&](const GainScene& g) {
    const DwellDecision d = decide(def, g.snapshot(kPast));
    return std::holds_alternative<KeepWaiting>(d) &&
           std::get<KeepWaiting>(d).recheck_after == def.recheck_interval;
  };
  GainScene g;
  g.picker_states.clear();
  EXPECT_TRUE(waits(g));
  g = {};
  g.travel.pop_back();  // wrong size
  EXPECT_TRUE(waits(g));
  g = {};
  g.robot_speed = 0;
  EXPECT_TRUE(waits(g));
  g = {};
  g.travel[2] = std::nan("");
  EXPECT_TRUE(waits(g));
  g = {};
  g.service = Millis{-1};
  EXPECT_TRUE(waits(g));
  g = {};
  g.tour_along_x(0);
  g.legs.pop_back();  // not n x (n + 1)
  EXPECT_TRUE(waits(g));
  g.tour_along_x(0);
  g.legs[5] = -1;
  EXPECT_TRUE(waits(g));
  g.legs[5] = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(waits(g));
  // The legacy snapshot (no issue-10 fields at all).
  g = {};
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(
      decide(def, DwellSnapshot{kPast, g.items, g.robots, g.picker_points, g.active})));
}

TEST(ExpectedGain, NoPickerCanReachHereButOneCanReachACandidate) {
  GainScene g;
  g.picker_states = {PickerState{{40, 0}, Millis{0}, 0.0}};  // stands at item 2
  EXPECT_EQ(chosen_of(decide(gain_def(), g.snapshot(kPast))), 2u);
}

TEST(ExpectedGain, TheOtherGatesStillComeFirst) {
  GainScene g;
  DwellPolicyDef def = gain_def();
  EXPECT_EQ(std::get<KeepWaiting>(decide(def, g.snapshot(Millis{30'000}))).recheck_after,
            Millis{60'000});
  g.items[0].times_skipped = 1;
  EXPECT_EQ(std::get<KeepWaiting>(decide(def, g.snapshot(kPast))).recheck_after, std::nullopt);
}

// Pickers in zones: only the zone's pickers serve an item. Item 0 is in
// zone 1, whose picker B stands at it but is busy for 100 s; picker A (zone
// 0) is free at (45, 0), beside item 2, which is in zone 0. The robot drives
// 1 m/s: detours 20 s and 80 s. Counting every picker, A comes to item 0 in
// 45 s: gains 45 - (20 + 35) = -10 s and 45 - (80 + 5) = -40 s, so it waits.
// By zones A never comes here: the wait here is B's 100 s, item 1 (zone 1)
// waits for B too (90 s left of B's work once the robot is there, then its
// 10 m walk: gain 100 - (20 + 100) = -20 s), and item 2 gains
// 100 - (80 + 5) = 15 s: it skips there.
TEST(ExpectedGain, InZonesOnlyTheZonesPickersServeAnItem) {
  GainScene g;
  g.robot_speed = 1.0;
  g.picker_states = {PickerState{{45, 0}, Millis{0}, 1.0, 0},
                     PickerState{{0, 0}, Millis{100'000}, 1.0, 1}};
  g.picker_points = {{45, 0}, {0, 0}};
  EXPECT_DOUBLE_EQ(expected_picker_wait_ms({0, 0}, g.picker_states), 45'000.0);
  EXPECT_DOUBLE_EQ(expected_picker_wait_ms({0, 0}, g.picker_states, 1), 100'000.0);
  EXPECT_DOUBLE_EQ(expected_picker_wait_ms({40, 0}, g.picker_states, 0), 5'000.0);
  EXPECT_TRUE(std::isinf(expected_picker_wait_ms({0, 0}, g.picker_states, 7)));
  const DwellPolicyDef def = gain_def();
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, g.snapshot(kPast))));
  g.items[0].zone = 1;
  g.items[1].zone = 1;
  g.items[2].zone = 0;
  EXPECT_EQ(chosen_of(decide(def, g.snapshot(kPast))), 2u);
  // An item no picker serves is never chosen: its wait is infinite.
  g.items[2].zone = 5;
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, g.snapshot(kPast))));
}

// The queue counts the robots that wait for a picker, not every robot near
// the candidate. Two robots in item 2's region: as the legacy queue (every
// robot nearby is ahead) they cost 2 x 10 s and item 1 wins (gain 5 s, as in
// RobotsQueuedAtTheCandidateCount); if neither waits (being served, passing
// by), item 2's gain is 20 s again; if both wait, they are ahead of this
// robot, shared by picker A, the one picker within 10 m: item 1 again.
TEST(ExpectedGain, OnlyRobotsWaitingForAPickerQueueAtACandidate) {
  GainScene g;
  g.robots = {{40, 2}, {38, 0}};
  const DwellPolicyDef def = gain_def();
  EXPECT_EQ(chosen_of(decide(def, g.snapshot(kPast))), 1u);
  g.waiting = std::vector<WaitingRobot>{};
  EXPECT_EQ(chosen_of(decide(def, g.snapshot(kPast))), 2u);
  g.waiting = std::vector<WaitingRobot>{{{40, 2}, Millis{5'000}}, {{38, 0}, Millis{1'000}}};
  EXPECT_EQ(chosen_of(decide(def, g.snapshot(kPast))), 1u);
  // With a second picker in item 2's region the two share the wait (10 s):
  // gain 20 - 10 = 10 s beats item 1's 5 s.
  g.picker_states.push_back(PickerState{{40, 5}, Millis{60'000}, 1.0});
  g.picker_points.push_back({40, 5});
  EXPECT_EQ(chosen_of(decide(def, g.snapshot(kPast))), 2u);
  // A robot waiting in another zone does not compete for the item's picker.
  g.picker_states.pop_back();
  g.picker_points.pop_back();
  g.items[2].zone = 0;
  g.waiting = std::vector<WaitingRobot>{{{40, 2}, Millis{5'000}, 1}, {{38, 0}, Millis{1'000}, 1}};
  EXPECT_EQ(chosen_of(decide(def, g.snapshot(kPast))), 2u);
}

// In place, the robots near it that have waited longer are ahead of it. At
// 1 m/s the detours are 20 s and 80 s and the robot waits (gains -10 s and
// -40 s). Two robots 1 m away (on the side away from item 1, outside its
// region) that have waited 200 s, longer than its 120 s, add 2 x 10 s here,
// with no picker within 10 m to share them: the wait here is 65 s, and item 1
// gains 65 - (20 + 35) = 10 s. Robots that came after it (60 s) are behind
// it and change nothing.
TEST(ExpectedGain, RobotsThatHaveWaitedLongerInPlaceAreAheadOfIt) {
  GainScene g;
  g.robot_speed = 1.0;
  const DwellPolicyDef def = gain_def();
  g.waiting = std::vector<WaitingRobot>{{{-1, 0}, Millis{60'000}}, {{0, -1}, Millis{60'000}}};
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, g.snapshot(kPast))));
  g.waiting = std::vector<WaitingRobot>{{{-1, 0}, Millis{200'000}}, {{0, -1}, Millis{200'000}}};
  EXPECT_EQ(chosen_of(decide(def, g.snapshot(kPast))), 1u);
  // A tie (the same dwell) is not ahead.
  g.waiting = std::vector<WaitingRobot>{{{-1, 0}, kPast}, {{0, -1}, kPast}};
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(def, g.snapshot(kPast))));
}

// A picker is sent when the robot arrives, so a busy picker's work goes on
// while the robot drives. Picker A at (45, 0) is busy for 100 s; the robot
// drives 2 m/s. Here: 100 + 45 = 145 s. Item 2, 20 s away: 80 s of A's work
// left, then 5 s of walk, and a 40 s detour: gain 145 - (40 + 85) = 20 s.
// (Counting A's whole 100 s at the candidate, as if the robot's drive took no
// time, would make both gains exactly 0 and the robot wait.)
TEST(ExpectedGain, ABusyPickersWorkGoesOnWhileTheRobotDrives) {
  GainScene g;
  g.robot_speed = 2.0;
  g.picker_states = {PickerState{{45, 0}, Millis{100'000}, 1.0}};
  EXPECT_EQ(chosen_of(decide(gain_def(), g.snapshot(kPast))), 2u);
  // Free already, nothing of it is left after the drive: AZeroGainIsNoReasonToSkip.
  g.picker_states = {PickerState{{45, 0}, Millis{0}, 1.0}};
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(gain_def(), g.snapshot(kPast))));
}

// With the tour's legs, the detour is what the new sequence drives more
// than the current one, to the tour's end. The tour 0 (x 0) -> 1 (x 10) ->
// 2 (x 40) -> end drives 80 m to an end at x 0 and 50 m to one at x 50.
TEST(ExpectedGain, TheDetourIsWhatTheNewTourDrivesMore) {
  GainScene g;
  g.robot_speed = 1.0;  // out-and-back detours 20 s and 80 s: WaitsWhenTheDetourOutweighsTheGain
  // skipped_last, the tour ending back at x 0: 0 -> 2 -> 1 -> 0 -> end and
  // 0 -> 1 -> 2 -> 0 -> end both drive 80 m, a detour of 0, so the gains are
  // the waits saved, 45 - 35 = 10 s and 45 - 5 = 40 s.
  g.tour_along_x(0);
  EXPECT_EQ(chosen_of(decide(gain_def(), g.snapshot(kPast))), 2u);
  // Ending at x 50 both skips drive 130 m, 80 m more: gains 45 - (80 + 35)
  // and 45 - (80 + 5), so it waits.
  g.tour_along_x(50);
  EXPECT_TRUE(std::holds_alternative<KeepWaiting>(decide(gain_def(), g.snapshot(kPast))));
  // return_after_chosen, end at x 50: 0 -> 1 -> 0 -> 2 -> end drives 70 m
  // (20 m more), 0 -> 2 -> 0 -> 1 -> end 130 m (80 m more). At 4 m/s the
  // gains are 45 - (5 + 35) = 5 s and 45 - (20 + 5) = 20 s.
  DwellPolicyDef def = gain_def();
  def.resequence = Resequence::kReturnAfterChosen;
  g.robot_speed = 4.0;
  EXPECT_EQ(chosen_of(decide(def, g.snapshot(kPast))), 2u);
  // A candidate off the line: item 3 at (20, 20), between 1 and 2 in the
  // tour 0 -> 1 -> 3 -> 2 -> end (Manhattan legs). Skipping to it and back
  // drives 40 + 40 m but saves the 30 + 40 m it cost between 1 and 2 less
  // their own 30 m, so its detour is 40 m (10 s), not the out-and-back's
  // 80 m (20 s). Pickers at (45, 0) and at item 3 make the waits 40 s here,
  // 30 s at item 1, 0 at item 3 and 5 s at item 2. Detours: item 1 20 m
  // (5 s; the out-and-back too), item 2 80 m (20 s; the same).
  g.items.insert(g.items.begin() + 2, PolicyItem{3, {20, 20}, 200, 0});
  g.travel = {0, 10, 40, 40};
  g.picker_states = {PickerState{{45, 0}, Millis{0}, 1.0}, PickerState{{20, 20}, Millis{0}, 1.0}};
  g.picker_points = {{45, 0}, {20, 20}};
  const auto manhattan = [](Point2 a, Point2 b) {
    return std::abs(a.x - b.x) + std::abs(a.y - b.y);
  };
  g.legs.clear();
  for (const PolicyItem& from : g.items) {
    for (const PolicyItem& to : g.items) g.legs.push_back(manhattan(from.position, to.position));
    g.legs.push_back(manhattan(from.position, {50, 0}));
  }
  const auto with_legs = expected_gains(def, g.snapshot(kPast), stats_of(def, g));
  ASSERT_TRUE(with_legs.has_value());
  EXPECT_EQ(*with_legs, (std::vector<double>{40'000 - (5'000 + 30'000), 40'000 - 10'000,
                                             40'000 - (20'000 + 5'000)}));
  EXPECT_EQ(chosen_of(decide(def, g.snapshot(kPast))), 2u);
  g.legs.clear();
  const auto out_and_back = expected_gains(def, g.snapshot(kPast), stats_of(def, g));
  ASSERT_TRUE(out_and_back.has_value());
  EXPECT_EQ((*out_and_back)[1], 40'000 - 20'000);
  // Malformed inputs give no gains (decide() then keeps waiting).
  g.tour_along_x(0);
  g.legs.pop_back();
  EXPECT_FALSE(expected_gains(def, g.snapshot(kPast), stats_of(def, g)).has_value());
}

}  // namespace
}  // namespace fleetpick
