// Picker dispatch (Controller::robot_needs_help) against a scan of every idle
// picker: on each robot arrival the picker sent must be the idle one with the
// least exact distance to the robot's site, ties by id, as the controller
// answered before it indexed idle pickers. The test tracks where each picker
// stands from the commands and events it observes (SendPicker's site,
// PickerSeen's site) and its state from the controller just before each
// arrival is handled.
#include <gtest/gtest.h>

#include <limits>
#include <tuple>
#include <variant>

#include "fleetpick/sim/world.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

namespace ctl = fleetpick::controller;

class DispatchTest : public ::testing::TestWithParam<std::tuple<int, int, const char*>> {};

TEST_P(DispatchTest, ArrivalsGetTheNearestIdlePicker) {
  const auto [robots, pickers_param, awareness] = GetParam();
  const int pickers = pickers_param;  // a lambda captures it (clang 14: no structured bindings)
  auto scenario =
      apply_override(simtest::small_scenario(), std::string("pickers.awareness=") + awareness);
  ASSERT_TRUE(scenario.ok()) << scenario.error().message;
  Scenario s = *scenario;
  s.robots.count = robots;
  s.pickers.count = pickers;
  s.orders.stream.orders_per_hour = 60.0 * robots;
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  auto world = World::create(s, **site, WorldOptions{});
  ASSERT_TRUE(world.ok()) << world.error().message;
  World& w = **world;

  // Pickers log in (spread over the faces) before the observer is attached:
  // an arrival is checked once every idle picker's stand has been seen.
  std::vector<uint32_t> stands(static_cast<size_t>(pickers), 0);
  std::vector<bool> seen(static_cast<size_t>(pickers), false);
  int32_t expected = -1;  // for the arrival being handled
  uint32_t arriving = 0;
  bool in_arrival = false;
  int checked = 0, mismatches = 0;
  w.set_observer([&](Millis, const ctl::Event* e, const ctl::Command* c) {
    if (e) {
      in_arrival = false;
      if (const auto* at = std::get_if<ctl::PickerSeen>(e)) {
        stands[at->picker.value] = at->site.value;
        seen[at->picker.value] = true;
      }
      if (const auto* a = std::get_if<ctl::RobotArrived>(e);
          a && s.pickers.awareness == PickerAwareness::kAll) {
        in_arrival = true;
        arriving = a->robot.value;
        expected = -1;
        bool all_seen = true;
        double best = std::numeric_limits<double>::infinity();
        for (int p = 0; p < pickers; ++p) {
          const auto view = w.controller().picker(PickerId{static_cast<uint32_t>(p)});
          if (!view || view->state != ctl::PickerState::kIdle) continue;
          all_seen = all_seen && seen[static_cast<size_t>(p)];
          const double d = (*site)->distance(stands[static_cast<size_t>(p)], a->site.value);
          if (d < best) {
            best = d;
            expected = p;
          }
        }
        in_arrival = all_seen;
      }
    }
    if (c) {
      if (const auto* send = std::get_if<ctl::SendPicker>(c)) {
        if (in_arrival && send->robot.value == arriving) {
          ++checked;
          if (static_cast<int32_t>(send->picker.value) != expected) {
            ++mismatches;
          }
          in_arrival = false;
        }
        stands[send->picker.value] = send->site.value;
        seen[send->picker.value] = true;
      }
    }
  });
  ASSERT_TRUE(w.advance_to(s.shift).ok());
  if (s.pickers.awareness == PickerAwareness::kAll) {
    EXPECT_GT(checked, 50);
    EXPECT_EQ(mismatches, 0) << "of " << checked << " dispatches on arrival";
  }
  auto result = w.finish();
  ASSERT_TRUE(result.ok()) << result.error().message;
  EXPECT_TRUE(check_invariants(*result).ok());
}

// 60 robots, 40 pickers: enough idle pickers for the bucket search and each
// one dispatched early (so its stand is known); on fewer pickers the idle
// ones are seldom all known, and the plain pass is what the default scenario
// (20 pickers) and its golden files take. Visibility and zone: invariants only.
INSTANTIATE_TEST_SUITE_P(Fleets, DispatchTest,
                         ::testing::Values(std::make_tuple(60, 40, "all"),
                                           std::make_tuple(60, 40, "visibility"),
                                           std::make_tuple(60, 40, "zone")));

}  // namespace
}  // namespace fleetpick::sim
