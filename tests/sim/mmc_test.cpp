// fleetpick's M/M/c model (the scenario keys of bench/scenarios/mmc.yaml)
// against the analytic Erlang-C mean wait in queue, and the same site with one
// picker and general pick times (M/G/1) against Pollaczek-Khinchine.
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
//
// M/G/1 checks what M/M/c cannot: that the pick time of a stop has the
// distribution the scenario gives, second moment included (a wrong variance
// moves Wq = lambda E[S^2] / (2 (1 - rho)) but leaves Little's law and the
// utilisation alone), and that a stop's service is the line's time plus one
// draw of the unit time per unit.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>
#include <tuple>
#include <vector>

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

// A pick's service time S: the line's time plus `units` draws of the unit time.
struct Service {
  ContinuousDist per_line;
  int64_t units = 1;
  ContinuousDist per_unit = Fixed{0};
  double mean_s = 0;         // E[S]
  double second_moment = 0;  // E[S^2], in s^2
};

Scenario queue_scenario(int c, const Service& service, double rho) {
  Scenario s = simtest::small_scenario();
  s.name = "mmc";
  s.shift = Millis{31LL * 3'600'000};
  s.warm_up = Millis{3'600'000};
  s.layout.slotting.sku_count = 1;
  s.orders.stream.profile.clear();
  s.orders.stream.orders_per_hour = rho * c / service.mean_s * 3600.0;
  s.orders.stream.lines_per_order = FixedCount{1};
  s.orders.stream.units_per_line = FixedCount{service.units};
  s.order_server.totes_per_robot = 1;
  s.robots.count = 150;
  s.induction = StationSection{150, Fixed{1}};
  s.packing = StationSection{150, Fixed{1}};
  s.pickers.count = c;
  s.pickers.pick_time_per_line_s = service.per_line;
  s.pickers.pick_time_per_unit_s = service.per_unit;
  s.policy.skipping_enabled = false;
  s.output.time_series_interval = Millis{3'600'000};
  return s;
}

struct WaitEstimate {
  double mean = 0;        // of the replications' mean waits, s
  double half_width = 0;  // of its 95 % confidence interval, s
  int64_t customers = 0;
  int64_t waited_robot = 0;  // orders that waited over 1 s for a robot
};

// Replications of independent seeds, each `hours` long after the 1 h warm-up;
// t95 is Student's t for replications - 1 degrees of freedom (two-sided 95 %).
struct Plan {
  size_t replications = 10;
  int64_t hours = 30;
  double t95 = 2.262;
};

// The wait in queue is a served visit's dwell.
WaitEstimate estimate_wait(Scenario s, const Plan& plan) {
  s.shift = s.warm_up + Millis{plan.hours * 3'600'000};
  WaitEstimate estimate;
  auto site = SiteModel::build(s, 2);
  EXPECT_TRUE(site.ok()) << site.error().message;
  if (!site.ok()) return estimate;
  const int replications = static_cast<int>(plan.replications);
  std::vector<double> means;
  for (int rep = 0; rep < replications; ++rep) {
    auto result = simulate(s, **site, static_cast<uint32_t>(rep));
    EXPECT_TRUE(result.ok()) << result.error().message;
    if (!result.ok()) return estimate;
    double sum = 0;
    int64_t n = 0;
    for (const VisitRecord& v : result->visits) {
      if (!v.served || v.arrival < s.warm_up) continue;
      sum += to_seconds(v.dwell());
      ++n;
    }
    EXPECT_GT(n, 1000) << "replication " << rep;
    estimate.customers += n;
    means.push_back(sum / static_cast<double>(n));
    // An order that waited for a robot would break the model: none may.
    for (const OrderRecord& o : result->orders)
      if (o.inducted && *o.inducted - o.release > Millis{1000}) ++estimate.waited_robot;
  }
  double mean = 0;
  for (double m : means) mean += m;
  mean /= replications;
  double var = 0;
  for (double m : means) var += (m - mean) * (m - mean);
  var /= replications - 1;
  estimate.mean = mean;
  estimate.half_width = plan.t95 * std::sqrt(var / replications);
  return estimate;
}

std::string fmt_model(const char* kind, int c, double rho, double mean_service_s) {
  char text[96];
  std::snprintf(text, sizeof text, "%s%d, rho %.2f, E[S] %.0f s", kind, c, rho, mean_service_s);
  return text;
}

// The interval must cover the theory and be narrow enough to mean something.
void expect_covers(const WaitEstimate& e, double theory, const char* model) {
  std::printf("%s: %lld customers, mean wait %.3f +- %.3f s, theory %.3f s\n", model,
              static_cast<long long>(e.customers), e.mean, e.half_width, theory);
  EXPECT_EQ(e.waited_robot, 0);
  EXPECT_LE(std::abs(e.mean - theory), e.half_width);
  EXPECT_LT(e.half_width, 0.12 * theory);
}

class MmcTest : public ::testing::TestWithParam<std::tuple<int, double, double>> {};

TEST_P(MmcTest, MeanWaitCiCoversErlangC) {
  const auto [c, mean_service_s, rho] = GetParam();
  const Service service{Exponential{mean_service_s}, 1, Fixed{0}, mean_service_s,
                        2 * mean_service_s * mean_service_s};
  const WaitEstimate e = estimate_wait(queue_scenario(c, service, rho), Plan{});
  const double theory = erlang_c_wait(c, rho * c / mean_service_s, 1.0 / mean_service_s);
  expect_covers(e, theory, fmt_model("M/M/", c, rho, mean_service_s).c_str());
}

INSTANTIATE_TEST_SUITE_P(Queues, MmcTest,
                         ::testing::Values(std::make_tuple(3, 20.0, 0.8),
                                           std::make_tuple(1, 30.0, 0.7),
                                           std::make_tuple(8, 40.0, 0.85)));

// P(Wq > t) of M/M/c served first come, first served:
// C(c, a) exp(-(c mu - lambda) t), C the Erlang-C probability of waiting.
double erlang_c_tail(int c, double lambda, double mu, double t_s) {
  return erlang_c_wait(c, lambda, mu) * (c * mu - lambda) * std::exp(-(c * mu - lambda) * t_s);
}

// A free picker takes the robot that has waited longest: by rule with
// pickers.dispatch: longest_waiting, and with the default nearest because
// the robots at one stop are equally near and a tie goes to the longest
// waiting. So the stop is M/M/c FIFO and the whole distribution of the wait
// is known, not only its mean: each replication's share of served visits
// that waited longer than t, for t = 0 and 0.5, 1 and 1.5 mean service
// times, must have a 95 % interval that covers the theory and is narrower
// than 10 % of it. Twenty replications of 100 h: ten of 30 h left the
// interval at 2 E[S] (P about 0.05) 23 % of it wide. (When nearest broke ties
// by robot id, the mean held, MmcTest, but the tail did not: P(Wq > 20 s)
// was 0.2434 for M/M/3 against 0.3552.)
class MmcFifoTest
    : public ::testing::TestWithParam<std::tuple<int, double, double, controller::PickerDispatch>> {
};

TEST_P(MmcFifoTest, WaitTailMatchesErlangC) {
  const auto [c, mean_service_s, rho, dispatch] = GetParam();
  const Service service{Exponential{mean_service_s}, 1, Fixed{0}, mean_service_s,
                        2 * mean_service_s * mean_service_s};
  Scenario s = queue_scenario(c, service, rho);
  s.pickers.dispatch = dispatch;
  const Plan plan{20, 100, 2.093};
  s.shift = s.warm_up + Millis{plan.hours * 3'600'000};
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  const double multiples[] = {0, 0.5, 1, 1.5};
  constexpr size_t kPoints = std::size(multiples);
  std::vector<std::array<double, kPoints>> shares;
  for (uint32_t rep = 0; rep < plan.replications; ++rep) {
    auto result = simulate(s, **site, rep);
    ASSERT_TRUE(result.ok()) << result.error().message;
    std::array<int64_t, kPoints> longer{};
    int64_t n = 0;
    for (const VisitRecord& v : result->visits) {
      if (!v.served || v.arrival < s.warm_up) continue;
      ++n;
      for (size_t i = 0; i < kPoints; ++i)
        longer[i] += to_seconds(v.dwell()) > multiples[i] * mean_service_s;
    }
    ASSERT_GT(n, 1000) << "replication " << rep;
    std::array<double, kPoints> share{};
    for (size_t i = 0; i < kPoints; ++i)
      share[i] = static_cast<double>(longer[i]) / static_cast<double>(n);
    shares.push_back(share);
  }
  const double lambda = rho * c / mean_service_s, mu = 1.0 / mean_service_s;
  const auto reps = static_cast<double>(plan.replications);
  for (size_t i = 0; i < kPoints; ++i) {
    double mean = 0, var = 0;
    for (const auto& share : shares) mean += share[i] / reps;
    for (const auto& share : shares) var += (share[i] - mean) * (share[i] - mean) / (reps - 1);
    const double half_width = plan.t95 * std::sqrt(var / reps);
    const double theory = erlang_c_tail(c, lambda, mu, multiples[i] * mean_service_s);
    std::printf("%s: P(Wq > %.0f s) = %.4f +- %.4f, theory %.4f\n",
                fmt_model("M/M/", c, rho, mean_service_s).c_str(), multiples[i] * mean_service_s,
                mean, half_width, theory);
    EXPECT_LE(std::abs(mean - theory), half_width) << "t = " << multiples[i] << " E[S]";
    EXPECT_LT(half_width, 0.1 * theory) << "t = " << multiples[i] << " E[S]";
  }
}

std::string fifo_case_name(const ::testing::TestParamInfo<MmcFifoTest::ParamType>& info) {
  const int c = std::get<0>(info.param);
  const double rho = std::get<2>(info.param);
  const bool nearest = std::get<3>(info.param) == controller::PickerDispatch::kNearest;
  return fmt::format("MM{}_rho{:.0f}_{}", c, rho * 100, nearest ? "nearest" : "longest_waiting");
}

INSTANTIATE_TEST_SUITE_P(
    Queues, MmcFifoTest,
    ::testing::Values(std::make_tuple(3, 20.0, 0.8, controller::PickerDispatch::kLongestWaiting),
                      std::make_tuple(8, 40.0, 0.85, controller::PickerDispatch::kLongestWaiting),
                      std::make_tuple(3, 20.0, 0.8, controller::PickerDispatch::kNearest),
                      std::make_tuple(8, 40.0, 0.85, controller::PickerDispatch::kNearest)),
    fifo_case_name);

// Pollaczek-Khinchine: Wq = lambda E[S^2] / (2 (1 - rho)) for M/G/1.
double pollaczek_khinchine_wait(double lambda, const Service& service) {
  const double rho = lambda * service.mean_s;
  return lambda * service.second_moment / (2 * (1 - rho));
}

struct Mg1Case {
  const char* name;
  Service service;
  double rho;
};

void PrintTo(const Mg1Case& m, std::ostream* os) { *os << m.name; }

class Mg1Test : public ::testing::TestWithParam<Mg1Case> {};

TEST_P(Mg1Test, MeanWaitCiCoversPollaczekKhinchine) {
  const Mg1Case& m = GetParam();
  // Ten replications of 30 h, as for M/M/c, leave these intervals too wide
  // (lognormal's tail the widest): all four cases came out 3-7 % low and one
  // interval missed. Twenty of 100 h (about 170 000 customers) put them
  // within 1-3 %; forty of 100 h gave 35.06, 40.33 and 42.72 s against
  // 35.00, 40.19 and 42.47 s: the shortfall was sampling, not a bias.
  const Plan plan{20, 100, 2.093};
  const WaitEstimate e = estimate_wait(queue_scenario(1, m.service, m.rho), plan);
  const double theory = pollaczek_khinchine_wait(m.rho / m.service.mean_s, m.service);
  expect_covers(e, theory, (fmt_model("M/G/", 1, m.rho, m.service.mean_s) + ", " + m.name).c_str());
}

// The second moments, in s^2: fixed d: d^2; uniform(a, b): (a^2 + ab + b^2) / 3;
// lognormal with mean m and sd s: m^2 + s^2; 6 s + the sum of three
// exponential unit times of 8 s (an Erlang-3): 30^2 + 3 * 8^2.
const Mg1Case kMg1Cases[] = {
    {"Deterministic", {Fixed{30}, 1, Fixed{0}, 30, 900}, 0.7},
    {"Uniform", {Uniform{10, 50}, 1, Fixed{0}, 30, 1033.0 + 1.0 / 3}, 0.7},
    {"Lognormal", {Lognormal{30, 40}, 1, Fixed{0}, 30, 900 + 1600}, 0.6},
    {"LinePlusUnits", {Fixed{6}, 3, Exponential{8}, 30, 900 + 192}, 0.7},
};
INSTANTIATE_TEST_SUITE_P(Queues, Mg1Test, ::testing::ValuesIn(kMg1Cases),
                         [](const ::testing::TestParamInfo<Mg1Case>& info) {
                           return std::string(info.param.name);
                         });

}  // namespace
}  // namespace fleetpick::sim
