// core/sort.h against std::sort on samples large enough for the radix sort
// (mixed signs, ties, the extremes, a constant run) and on small ones.
#include "fleetpick/core/sort.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <vector>

#include "fleetpick/core/rng.h"

namespace fleetpick {
namespace {

template <typename T>
void expect_std_sort_order(std::vector<T> values) {
  std::vector<T> want = values;
  std::sort(want.begin(), want.end());
  sort_ascending(values);
  ASSERT_EQ(values.size(), want.size());
  size_t mismatches = 0;
  for (size_t i = 0; i < values.size(); ++i) mismatches += values[i] == want[i] ? 0 : 1;
  EXPECT_EQ(mismatches, 0u) << "of " << values.size();
}

TEST(Sort, Int64MatchesStdSort) {
  Rng rng(3);
  std::vector<int64_t> mixed, small_times, constant(6000, -7);
  for (int i = 0; i < 30000; ++i) mixed.push_back(rng.uniform_int(-1'000'000'000, 1'000'000'000));
  mixed.push_back(std::numeric_limits<int64_t>::min());
  mixed.push_back(std::numeric_limits<int64_t>::max());
  for (int i = 0; i < 20000; ++i) small_times.push_back(rng.uniform_int(0, 900'000));
  for (int i = 0; i < 500; ++i) small_times.push_back(small_times[static_cast<size_t>(i)]);
  for (const auto& sample : {mixed, small_times, constant, std::vector<int64_t>{5, -2, 9, 0}}) {
    SCOPED_TRACE(sample.size());
    expect_std_sort_order(sample);
  }
}

TEST(Sort, DoubleMatchesStdSort) {
  Rng rng(4);
  std::vector<double> mixed, seconds;
  for (int i = 0; i < 30000; ++i) mixed.push_back((rng.uniform01() - 0.4) * 1e7);
  mixed.push_back(std::numeric_limits<double>::infinity());
  mixed.push_back(-std::numeric_limits<double>::infinity());
  mixed.push_back(std::numeric_limits<double>::denorm_min());
  for (int i = 0; i < 20000; ++i)
    seconds.push_back(static_cast<double>(rng.uniform_int(0, 900'000)) / 1000.0);
  for (const auto& sample : {mixed, seconds, std::vector<double>{2.5, -1.0, 0.5}}) {
    SCOPED_TRACE(sample.size());
    expect_std_sort_order(sample);
  }
}

}  // namespace
}  // namespace fleetpick
