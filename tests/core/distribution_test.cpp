#include "fleetpick/core/distribution.h"

#include <gtest/gtest.h>

#include <cmath>

namespace fleetpick {
namespace {

double sample_mean(const ContinuousDist& d, int n, double* variance = nullptr) {
  Rng rng(11);
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = sample(d, rng);
    EXPECT_GE(x, 0.0);
    sum += x;
    sum2 += x * x;
  }
  const double mean = sum / n;
  if (variance) *variance = sum2 / n - mean * mean;
  return mean;
}

TEST(ContinuousDist, MeansMatchTheory) {
  const int n = 200000;
  EXPECT_DOUBLE_EQ(sample_mean(Fixed{3.5}, 10), 3.5);
  EXPECT_NEAR(sample_mean(Uniform{2, 6}, n), 4.0, 0.02);
  EXPECT_NEAR(sample_mean(Triangular{1, 2, 6}, n), 3.0, 0.02);
  double var = 0;
  EXPECT_NEAR(sample_mean(Exponential{5}, n, &var), 5.0, 0.05);
  EXPECT_NEAR(var, 25.0, 0.8);
  EXPECT_NEAR(sample_mean(Lognormal{10, 5}, n, &var), 10.0, 0.06);
  EXPECT_NEAR(std::sqrt(var), 5.0, 0.1);
}

TEST(ContinuousDist, EmpiricalDrawsOnlyObservedValues) {
  Empirical d{{1.0, 2.0, 4.0}};
  Rng rng(2);
  for (int i = 0; i < 1000; ++i) {
    const double x = sample(d, rng);
    EXPECT_TRUE(x == 1.0 || x == 2.0 || x == 4.0);
  }
  EXPECT_NEAR(mean_of(d), 7.0 / 3.0, 1e-12);
}

TEST(ContinuousDist, ValidationNamesTheKey) {
  const Status s = validate(Triangular{5, 1, 2}, "picker.pick_time");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("picker.pick_time"), std::string::npos);
  EXPECT_FALSE(validate(Exponential{0}, "k").ok());
  EXPECT_FALSE(validate(Empirical{}, "k").ok());
  EXPECT_TRUE(validate(Lognormal{3, 1}, "k").ok());
}

TEST(ContinuousDist, DurationRoundsToMillis) {
  Rng rng(1);
  EXPECT_EQ(sample_duration(Fixed{1.2345}, rng), Millis{1235});
  EXPECT_EQ(sample_duration(Fixed{0}, rng), Millis{0});
}

double discrete_mean(const DiscreteDist& d, int n, int64_t* min_seen) {
  Rng rng(9);
  double sum = 0;
  *min_seen = INT64_MAX;
  for (int i = 0; i < n; ++i) {
    const int64_t k = sample(d, rng);
    *min_seen = std::min(*min_seen, k);
    sum += static_cast<double>(k);
  }
  return sum / n;
}

TEST(DiscreteDist, MeansAndSupportMatchTheory) {
  const int n = 200000;
  int64_t lo = 0;
  EXPECT_NEAR(discrete_mean(UniformCount{1, 5}, n, &lo), 3.0, 0.02);
  EXPECT_EQ(lo, 1);
  EXPECT_NEAR(discrete_mean(GeometricCount{2.5, 1}, n, &lo), 2.5, 0.02);
  EXPECT_EQ(lo, 1);
  EXPECT_NEAR(discrete_mean(PoissonCount{3.0, 0}, n, &lo), 3.0, 0.02);
  EXPECT_EQ(lo, 0);
  // Large means are split into exact pieces.
  EXPECT_NEAR(discrete_mean(PoissonCount{75.0, 0}, 50000, &lo), 75.0, 0.15);
  EXPECT_NEAR(discrete_mean(PoissonCount{2.0, 1}, n, &lo), 2.0, 0.02);
  EXPECT_EQ(lo, 1);
}

TEST(DiscreteDist, ValidationRejectsImpossibleParameters) {
  EXPECT_FALSE(validate(UniformCount{3, 2}, "k").ok());
  EXPECT_FALSE(validate(GeometricCount{0.5, 1}, "k").ok());
  EXPECT_FALSE(validate(FixedCount{0}, "k").ok());
  EXPECT_TRUE(validate(PoissonCount{1.5, 1}, "k").ok());
}

}  // namespace
}  // namespace fleetpick
