// fleetpick's M/M/c model (the scenario keys of bench/scenarios/mmc.yaml)
// against the analytic Erlang-C mean wait in queue.
//
// Poisson orders of 1 line x 1 unit, one SKU (every robot visits the same
// stop, so a picker never walks), exponential pick times, no skipping, and
// robots and station lanes enough that an order never waits for a robot: the
// robots' drive from induction to the stop is the same for all, so they
// reach the stop as a Poisson stream, and the stop is an M/M/c queue whose
// wait is a served visit's dwell. Ten replications of 30 h each (after a 1 h
// warm-up, visits arriving from then on) give a 95 % confidence interval of
// the mean wait (Student t, 9 degrees of freedom), which must cover the
// Erlang-C value and be narrow enough (at most 12 % of it) to mean something.
// The seeds are fixed, so the verdict is reproducible.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <tuple>

#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

// Wq of M/M/c with arrival rate lambda and service rate mu (per second).
double erlang_c_wait(int c, double lambda, double mu) {
  const double a = lambda / mu, rho = a / c;
  double term = 1.0, sum = 0.0;  // a^k / k!
  for (int k = 0; k < c; ++k) {
    sum += term;
    term *= a / (k + 1);
  }
  const double last = term / (1 - rho);  // a^c / c! / (1 - rho)
  return last / (sum + last) / (c * mu - lambda);
}

Scenario mmc_scenario(int c, double mean_service_s, double rho) {
  Scenario s = simtest::small_scenario();
  s.name = "mmc";
  s.shift = Millis{31LL * 3'600'000};
  s.warm_up = Millis{3'600'000};
  s.layout.slotting.sku_count = 1;
  s.orders.stream.profile.clear();
  s.orders.stream.orders_per_hour = rho * c / mean_service_s * 3600.0;
  s.orders.stream.lines_per_order = FixedCount{1};
  s.orders.stream.units_per_line = FixedCount{1};
  s.order_server.totes_per_robot = 1;
  s.robots.count = 150;
  s.induction = StationSection{150, Fixed{1}};
  s.packing = StationSection{150, Fixed{1}};
  s.pickers.count = c;
  s.pickers.pick_time_per_line_s = Exponential{mean_service_s};
  s.pickers.pick_time_per_unit_s = Fixed{0};
  s.policy.skipping_enabled = false;
  s.output.time_series_interval = Millis{3'600'000};
  return s;
}

class MmcTest : public ::testing::TestWithParam<std::tuple<int, double, double>> {};

TEST_P(MmcTest, MeanWaitCiCoversErlangC) {
  const auto [c, mean_service_s, rho] = GetParam();
  const Scenario s = mmc_scenario(c, mean_service_s, rho);
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  constexpr int kReplications = 10;
  constexpr double kT95 = 2.262;  // Student t, 9 degrees of freedom, two-sided 95 %
  std::vector<double> means;
  int64_t customers = 0, waited_robot = 0;
  for (int rep = 0; rep < kReplications; ++rep) {
    auto result = simulate(s, **site, static_cast<uint32_t>(rep));
    ASSERT_TRUE(result.ok()) << result.error().message;
    double sum = 0;
    int64_t n = 0;
    for (const VisitRecord& v : result->visits) {
      if (!v.served || v.arrival < s.warm_up) continue;
      sum += to_seconds(v.dwell());
      ++n;
    }
    ASSERT_GT(n, 1000) << "replication " << rep;
    customers += n;
    means.push_back(sum / static_cast<double>(n));
    // An order that waited for a robot would break the model: none may.
    for (const OrderRecord& o : result->orders)
      if (o.inducted && *o.inducted - o.release > Millis{1000}) ++waited_robot;
  }
  double mean = 0;
  for (double m : means) mean += m;
  mean /= kReplications;
  double var = 0;
  for (double m : means) var += (m - mean) * (m - mean);
  var /= kReplications - 1;
  const double half_width = kT95 * std::sqrt(var / kReplications);
  const double theory = erlang_c_wait(c, rho * c / mean_service_s, 1.0 / mean_service_s);
  std::printf(
      "M/M/%d, rho %.2f, 1/mu %.0f s: %lld customers, mean wait %.3f +- %.3f s, Erlang C %.3f s\n",
      c, rho, mean_service_s, static_cast<long long>(customers), mean, half_width, theory);
  EXPECT_EQ(waited_robot, 0);
  EXPECT_LE(std::abs(mean - theory), half_width);
  EXPECT_LT(half_width, 0.12 * theory);
}

INSTANTIATE_TEST_SUITE_P(Queues, MmcTest,
                         ::testing::Values(std::make_tuple(3, 20.0, 0.8),
                                           std::make_tuple(1, 30.0, 0.7),
                                           std::make_tuple(8, 40.0, 0.85)));

}  // namespace
}  // namespace fleetpick::sim
