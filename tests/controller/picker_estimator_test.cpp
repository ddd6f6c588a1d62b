// PickerEstimator (controller/picker_estimator.h): walks interpolated from
// the last known site towards the target at the walking speed, clamped
// there; distances through the site distances; service remaining from the
// mean per line, floored at 0.
#include "fleetpick/controller/picker_estimator.h"

#include <gtest/gtest.h>

namespace fleetpick::controller {
namespace {

class PickerEstimatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    LayoutSection layout;
    layout.generate.aisles = 4;
    layout.generate.bays_per_side = 8;
    auto built = SiteModel::build(layout, 1);
    ASSERT_TRUE(built.ok()) << built.error().message;
    site_ = std::move(built).value().release();
  }
  static void TearDownTestSuite() {
    delete site_;
    site_ = nullptr;
  }
  // Two sites a good walk apart.
  static std::pair<SiteId, SiteId> far_pair() {
    size_t best_a = 0, best_b = 0;
    double best = 0;
    for (size_t b = 0; b < site_->site_count(); ++b)
      if (site_->distance(0, b) > best) best = site_->distance(0, b), best_b = b;
    return {SiteId{static_cast<uint32_t>(best_a)}, SiteId{static_cast<uint32_t>(best_b)}};
  }
  static const SiteModel* site_;
};
const SiteModel* PickerEstimatorTest::site_ = nullptr;

constexpr double kSpeed = 1.25;

TEST_F(PickerEstimatorTest, AnIdlePickerIsWhereItLoggedInOrAtInduction) {
  PickerEstimator e(*site_, kSpeed, Millis{10'000});
  const auto [a, b] = far_pair();
  e.logged_in(PickerId{0}, a);
  e.logged_in(PickerId{1}, std::nullopt);
  EXPECT_EQ(e.position(PickerId{0}, Millis{5'000}), site_->point(a.value));
  EXPECT_EQ(e.position(PickerId{1}, Millis{5'000}), site_->point(site_->induction_site()));
  EXPECT_EQ(e.position(PickerId{7}, Millis{0}), site_->point(site_->induction_site()));
  EXPECT_DOUBLE_EQ(e.distance_to(PickerId{0}, b, Millis{0}), site_->distance(a.value, b.value));
  EXPECT_EQ(e.time_to_arrival(PickerId{0}, Millis{0}), Millis{0});
  EXPECT_EQ(e.service_remaining(PickerId{0}, Millis{0}), Millis{0});
}

TEST_F(PickerEstimatorTest, AWalkIsInterpolatedAtTheSpeedAndClampedAtTheTarget) {
  PickerEstimator e(*site_, kSpeed, Millis{10'000});
  const auto [a, b] = far_pair();
  const double d = site_->distance(a.value, b.value);
  ASSERT_GT(d, 10.0);
  e.logged_in(PickerId{0}, a);
  const Millis sent{100'000};
  e.sent(PickerId{0}, b, sent);
  const Millis half{sent.count() + static_cast<int64_t>(d / 2 / kSpeed * 1000)};
  const Point2 pa = site_->point(a.value), pb = site_->point(b.value);
  const Point2 mid = e.position(PickerId{0}, half);
  EXPECT_NEAR(mid.x, (pa.x + pb.x) / 2, 0.01);
  EXPECT_NEAR(mid.y, (pa.y + pb.y) / 2, 0.01);
  EXPECT_NEAR(e.distance_to(PickerId{0}, b, half), d / 2, 0.01);
  // Back to where it set off is also half the walk.
  EXPECT_NEAR(e.distance_to(PickerId{0}, a, half), d / 2, 0.01);
  EXPECT_NEAR(static_cast<double>(e.time_to_arrival(PickerId{0}, half).count()),
              d / 2 / kSpeed * 1000, 2.0);
  const Millis late{sent.count() + static_cast<int64_t>(3 * d / kSpeed * 1000)};
  EXPECT_EQ(e.position(PickerId{0}, late), pb);
  EXPECT_EQ(e.time_to_arrival(PickerId{0}, late), Millis{0});
  EXPECT_DOUBLE_EQ(e.distance_to(PickerId{0}, b, late), 0.0);
  e.arrived(PickerId{0});
  EXPECT_EQ(e.position(PickerId{0}, late), pb);
}

TEST_F(PickerEstimatorTest, ServiceRemainingIsTheMeanPerLineLessTheTimeSpentFlooredAtZero) {
  PickerEstimator e(*site_, kSpeed, Millis{10'000});
  const auto [a, b] = far_pair();
  e.logged_in(PickerId{0}, a);
  e.sent(PickerId{0}, b, Millis{0});
  e.picking_started(PickerId{0}, 3, Millis{50'000});
  EXPECT_EQ(e.position(PickerId{0}, Millis{50'000}), site_->point(b.value));
  EXPECT_EQ(e.service_remaining(PickerId{0}, Millis{50'000}), Millis{30'000});
  EXPECT_EQ(e.service_remaining(PickerId{0}, Millis{62'000}), Millis{18'000});
  EXPECT_EQ(e.service_remaining(PickerId{0}, Millis{90'000}), Millis{0});
  e.stop_served(PickerId{0});
  EXPECT_EQ(e.service_remaining(PickerId{0}, Millis{51'000}), Millis{0});
  EXPECT_EQ(e.position(PickerId{0}, Millis{99'000}), site_->point(b.value));
}

TEST_F(PickerEstimatorTest, ASightingMovesAnIdlePicker) {
  PickerEstimator e(*site_, kSpeed, Millis{10'000});
  const auto [a, b] = far_pair();
  e.logged_in(PickerId{2}, a);
  e.seen(PickerId{2}, b);
  EXPECT_EQ(e.position(PickerId{2}, Millis{0}), site_->point(b.value));
}

}  // namespace
}  // namespace fleetpick::controller
