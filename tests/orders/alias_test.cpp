// Walker's alias table (orders/stream.h): empirical frequencies within
// statistical bounds, zero and negative weights never drawn, degenerate
// tables, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fleetpick/orders/stream.h"

namespace fleetpick {
namespace {

std::vector<double> frequencies(const AliasTable& table, int draws, uint64_t seed) {
  Rng rng(seed);
  std::vector<double> counts(table.size(), 0);
  for (int i = 0; i < draws; ++i) {
    const size_t k = table.sample(rng);
    EXPECT_LT(k, table.size());
    if (k < counts.size()) ++counts[k];
  }
  for (double& c : counts) c /= draws;
  return counts;
}

// Each frequency within 5 binomial standard deviations of its probability.
void expect_frequencies(const std::vector<double>& weights, uint64_t seed) {
  const int n = 400'000;
  double total = 0;
  for (double w : weights) total += std::max(w, 0.0);
  const auto f = frequencies(AliasTable(weights), n, seed);
  for (size_t i = 0; i < weights.size(); ++i) {
    const double p = std::max(weights[i], 0.0) / total;
    if (p == 0) {
      EXPECT_EQ(f[i], 0.0) << "index " << i << " has weight " << weights[i];
    } else {
      EXPECT_NEAR(f[i], p, 5 * std::sqrt(p * (1 - p) / n)) << "index " << i;
    }
  }
}

TEST(AliasTable, FrequenciesFollowTheWeights) {
  expect_frequencies({1, 2, 3, 4}, 1);
  expect_frequencies({0.7, 0.1, 0.1, 0.05, 0.05}, 2);
  // Zipf over 50 items, as the slotting generator makes them.
  std::vector<double> zipf;
  for (int r = 1; r <= 50; ++r) zipf.push_back(1.0 / r);
  expect_frequencies(zipf, 3);
}

TEST(AliasTable, ZeroAndNegativeWeightsAreNeverDrawn) {
  expect_frequencies({0, 1, 0, 3, 0}, 4);
  expect_frequencies({-2, 5, 0, 1}, 5);
  // One non-zero weight among many zeros: only it is drawn.
  std::vector<double> one(100, 0.0);
  one[37] = 1e-6;
  const AliasTable table(one);
  Rng rng(6);
  for (int i = 0; i < 10'000; ++i) ASSERT_EQ(table.sample(rng), 37u);
}

TEST(AliasTable, AllZeroWeightsDrawUniformly) {
  // Documented fallback: no information, every item equally likely.
  const auto f = frequencies(AliasTable({0, 0, 0, 0}), 200'000, 7);
  for (double x : f) EXPECT_NEAR(x, 0.25, 5 * std::sqrt(0.25 * 0.75 / 200'000));
}

TEST(AliasTable, SingleItemAndSize) {
  const AliasTable one({3.0});
  EXPECT_EQ(one.size(), 1u);
  Rng rng(8);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(one.sample(rng), 0u);
  EXPECT_EQ(AliasTable(std::vector<double>{}).size(), 0u);
  EXPECT_EQ(AliasTable({1, 2, 3}).size(), 3u);
}

TEST(AliasTable, SameSeedSameDraws) {
  const AliasTable table({5, 1, 1, 3});
  Rng a(9), b(9);
  for (int i = 0; i < 1000; ++i) EXPECT_EQ(table.sample(a), table.sample(b));
}

}  // namespace
}  // namespace fleetpick
