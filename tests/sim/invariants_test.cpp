// check_invariants on hand-built results (each invariant can fail, and a
// zero-length service is not an overlap), and on real runs whose pick
// times often round to 0 ms.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fleetpick/sim/simulator.h"
#include "sim/sim_test_util.h"

namespace fleetpick::sim {
namespace {

using ::testing::HasSubstr;

VisitRecord served(uint32_t robot, int64_t arrival, int64_t start, int64_t end, int32_t picker) {
  VisitRecord v;
  v.robot = robot;
  v.arrival = Millis{arrival};
  v.dwell_end = Millis{start};
  v.service_end = Millis{end};
  v.served = true;
  v.lines = 1;
  v.units = 1;
  v.picker = picker;
  return v;
}

// A consistent result around the given served visits: one order holding all
// their lines, all picked.
SimResult result_with(std::vector<VisitRecord> visits, int robots, int pickers) {
  SimResult r;
  r.horizon = Millis{3'600'000};
  r.robots = robots;
  r.pickers = pickers;
  OrderRecord order;
  order.external_id = "O1";
  order.inducted = Millis{0};
  for (const auto& v : visits) {
    order.lines += v.lines;
    order.lines_picked += v.lines;
    order.units += v.units;
  }
  r.lines_total = r.lines_picked = order.lines;
  r.units_total = r.units_picked = order.units;
  r.orders.push_back(order);
  r.visits = std::move(visits);
  return r;
}

TEST(CheckInvariants, ZeroLengthServiceBeforeAnotherAtTheSameInstantIsNoOverlap) {
  // The picker finishes robot 0's zero-length service at t=5000 and starts
  // robot 1's at t=5000. Robot 1's visit is listed first: sorting by service
  // start alone kept that order and reported a false overlap.
  const SimResult r = result_with({served(1, 2000, 5000, 9000, 0), served(0, 1000, 5000, 5000, 0)},
                                  /*robots=*/2, /*pickers=*/1);
  const Status s = check_invariants(r);
  EXPECT_TRUE(s.ok()) << s.error().message;
}

TEST(CheckInvariants, SeveralZeroLengthServicesAtOneInstant) {
  const SimResult r = result_with({served(2, 0, 5000, 7000, 0), served(1, 0, 5000, 5000, 0),
                                   served(0, 0, 5000, 5000, 0), served(3, 0, 7000, 7000, 0)},
                                  /*robots=*/4, /*pickers=*/1);
  const Status s = check_invariants(r);
  EXPECT_TRUE(s.ok()) << s.error().message;
}

TEST(CheckInvariants, TouchingServicesDoNotOverlap) {
  const SimResult r = result_with({served(1, 0, 9000, 9500, 0), served(0, 0, 5000, 9000, 0)},
                                  /*robots=*/2, /*pickers=*/1);
  EXPECT_TRUE(check_invariants(r).ok());
}

TEST(CheckInvariants, RealPickerOverlapIsStillFound) {
  const SimResult r = result_with({served(0, 0, 5000, 9000, 0), served(1, 0, 8999, 9500, 0)},
                                  /*robots=*/2, /*pickers=*/1);
  const Status s = check_invariants(r);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "picker 0 serves two robots at once (t=8999 ms)");
}

TEST(CheckInvariants, ServiceInsideAZeroLengthInstantOfAnotherIsAnOverlap) {
  // A zero-length service strictly inside another one is a real overlap.
  const SimResult r = result_with({served(0, 0, 5000, 9000, 0), served(1, 0, 6000, 6000, 0)},
                                  /*robots=*/2, /*pickers=*/1);
  EXPECT_FALSE(check_invariants(r).ok());
}

TEST(CheckInvariants, ZeroLengthRobotVisitBeforeTheNextAtTheSameInstant) {
  // Robot 0 is served instantly at t=3000 (no dwell, 0 ms service), then
  // arrives at a stop at the same site at t=3000.
  const SimResult r = result_with({served(0, 3000, 3500, 4000, 0), served(0, 3000, 3000, 3000, 1)},
                                  /*robots=*/1, /*pickers=*/2);
  const Status s = check_invariants(r);
  EXPECT_TRUE(s.ok()) << s.error().message;
}

TEST(CheckInvariants, RealRobotOverlapIsStillFound) {
  const SimResult r = result_with({served(0, 1000, 1500, 4000, 0), served(0, 3000, 3500, 3600, 1)},
                                  /*robots=*/1, /*pickers=*/2);
  const Status s = check_invariants(r);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.error().message, HasSubstr("robot 0 is at two stops at once (t=3000 ms)"));
}

TEST(CheckInvariants, OtherViolationsAreFound) {
  SimResult back = result_with({served(0, 5000, 4000, 6000, 0)}, 1, 1);
  EXPECT_THAT(check_invariants(back).error().message, HasSubstr("goes back in time"));
  SimResult counts = result_with({served(0, 0, 1000, 2000, 0)}, 1, 1);
  counts.lines_picked = 0;
  EXPECT_FALSE(check_invariants(counts).ok());
}

// End to end: exponential pick times with a mean of a few milliseconds, so
// that most services round to 0 ms, on a small site where robots queue at
// the same stops. The run must pass its invariants on every seed.
TEST(CheckInvariants, RunsWithPickTimesRoundingToZeroPass) {
  int zero_services = 0;
  for (uint64_t seed : {1, 2, 3, 4}) {
    SCOPED_TRACE(seed);
    Scenario s = simtest::small_scenario();
    s.seed = seed;
    s.shift = Millis{4 * 3'600'000};
    s.orders.stream.orders_per_hour = 600;
    s.robots.count = 24;
    s.pickers.count = 4;
    s.layout.slotting.sku_count = 6;  // few stops: robots meet at the same ones
    s.pickers.pick_time_per_line_s = Exponential{0.0008};
    s.pickers.pick_time_per_unit_s = Exponential{0.0004};
    s.pickers.place_time_per_line_s = Exponential{0.0008};
    s.pickers.maintenance_time_per_line_s = Exponential{0.0008};
    const simtest::SimRun run = simtest::run_scenario(s);
    ASSERT_TRUE(run.site);
    for (const auto& v : run.result.visits)
      if (v.served && v.service_end == v.dwell_end) ++zero_services;
    const Status st = check_invariants(run.result);
    EXPECT_TRUE(st.ok()) << st.error().message;
  }
  EXPECT_GT(zero_services, 100);  // the case under test does occur
}

#if defined(__SANITIZE_ADDRESS__) && defined(NDEBUG)
#error "the asan preset is CI's build with assertions on: it must not define NDEBUG"
#endif

}  // namespace
}  // namespace fleetpick::sim
