// live::ScriptedFleet alone: the script it follows on the site clock.
#include "fleetpick/live/scripted_fleet.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

namespace fleetpick::live {
namespace {

namespace ctl = fleetpick::controller;

const SiteModel& test_site() {
  static const std::unique_ptr<SiteModel> site = [] {
    LayoutSection layout;
    layout.generate.aisles = 4;
    layout.generate.bays_per_side = 6;
    auto built = SiteModel::build(layout, 1);
    EXPECT_TRUE(built.ok()) << (built.ok() ? "" : built.error().message);
    return std::move(built).value();
  }();
  return *site;
}

std::unique_ptr<ScriptedFleet> fleet(int robots = 2) {
  ScriptedFleetOptions options;
  options.speed_mps = 2.0;
  options.induction_time = Millis{5'000};
  options.unload_time = Millis{7'000};
  auto made = ScriptedFleet::create(test_site(), robots, options);
  EXPECT_TRUE(made.ok());
  return std::move(made).value();
}

Millis drive_time(size_t from, size_t to) {
  return Millis{
      static_cast<int64_t>(std::ceil(test_site().distance(from, to) / 2.0 * 1000.0 - 1e-9))};
}

TEST(ScriptedFleet, ReportsEachCommandsOutcomeAtItsTime) {
  auto f = fleet();
  const SiteModel& site = test_site();
  const SiteId packing{static_cast<uint32_t>(site.packing_site())};
  f->apply(Millis{0}, ctl::QueueForInduction{RobotId{0}});
  auto now = f->poll(Millis{0});
  ASSERT_EQ(now.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<ctl::RobotAtInduction>(now[0].event));
  f->apply(Millis{0}, ctl::LoadOrderSet{RobotId{0}, {OrderId{0}}});
  EXPECT_EQ(f->next_report_time(), Millis{5'000});
  EXPECT_TRUE(f->poll(Millis{4'999}).empty());
  ASSERT_EQ(f->poll(Millis{5'000}).size(), 1u);
  f->apply(Millis{5'000}, ctl::DriveTo{RobotId{0}, packing, ctl::Destination::kPacking});
  const Millis arrive = Millis{5'000} + drive_time(site.induction_site(), packing.value);
  EXPECT_EQ(f->next_report_time(), arrive);
  // Half way there, it is between the two.
  const Point2 a = site.point(site.induction_site()), b = site.point(packing.value);
  const Point2 mid = f->robot_position(RobotId{0}, Millis{5'000} + (arrive - Millis{5'000}) / 2);
  EXPECT_NEAR(mid.x, (a.x + b.x) / 2, 0.1);
  EXPECT_NEAR(mid.y, (a.y + b.y) / 2, 0.1);
  const auto reports = f->poll(arrive + Millis{7'000});
  ASSERT_EQ(reports.size(), 2u);
  EXPECT_EQ(reports[0].at, arrive);
  EXPECT_EQ(std::get<ctl::RobotArrived>(reports[0].event).site, packing);
  EXPECT_EQ(reports[1].at, arrive + Millis{7'000});
  EXPECT_TRUE(std::holds_alternative<ctl::RobotUnloaded>(reports[1].event));
  EXPECT_EQ(f->robot_position(RobotId{0}, arrive + Millis{8'000}).x, b.x);
  EXPECT_FALSE(f->next_report_time().has_value());
}

TEST(ScriptedFleet, APausedRobotReportsAsLateAsItStoodStill) {
  auto f = fleet();
  f->apply(Millis{0}, ctl::LoadOrderSet{RobotId{0}, {OrderId{0}}});
  ASSERT_TRUE(f->pause(RobotId{0}, true).ok());
  EXPECT_TRUE(f->paused(RobotId{0}));
  EXPECT_FALSE(f->next_report_time().has_value());
  EXPECT_TRUE(f->poll(Millis{6'000}).empty());
  ASSERT_TRUE(f->pause(RobotId{0}, false).ok());  // resumed at t=6 s: held 6 s
  EXPECT_EQ(f->next_report_time(), Millis{11'000});
  EXPECT_TRUE(f->poll(Millis{10'999}).empty());
  EXPECT_EQ(f->poll(Millis{11'000}).size(), 1u);
  EXPECT_FALSE(f->pause(RobotId{5}, true).ok());
}

TEST(ScriptedFleet, ARobotTakenOutIsListedOnceReportsNothingAndComesBack) {
  auto f = fleet();
  int notified = 0;
  f->set_notify([&] { ++notified; });
  const SiteId far{static_cast<uint32_t>(test_site().packing_site())};
  f->apply(Millis{0}, ctl::DriveTo{RobotId{1}, far, ctl::Destination::kStop});
  ASSERT_TRUE(f->take_out(RobotId{1}).ok());
  EXPECT_EQ(notified, 1);
  EXPECT_FALSE(f->take_out(RobotId{1}).ok());
  EXPECT_FALSE(f->pause(RobotId{1}, true).ok());
  EXPECT_THAT(f->out_of_service(), ::testing::ElementsAre(RobotId{1}));
  EXPECT_TRUE(f->out_of_service().empty());
  EXPECT_TRUE(f->poll(Millis{3'600'000}).empty());
  ASSERT_TRUE(f->bring_back(RobotId{1}).ok());
  EXPECT_EQ(notified, 2);
  const auto back = f->poll(Millis{3'600'000});
  ASSERT_EQ(back.size(), 1u);
  // Taken out at t=0, it had not left: it is back where it started.
  EXPECT_EQ(std::get<ctl::RobotBackInService>(back[0].event).site,
            SiteId{static_cast<uint32_t>(test_site().induction_site())});
  EXPECT_FALSE(f->bring_back(RobotId{0}).ok());
  EXPECT_FALSE(ScriptedFleet::create(test_site(), 0, {}).ok());
}

}  // namespace
}  // namespace fleetpick::live
