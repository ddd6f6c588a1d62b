// The random streams are pinned to literal outputs: a change to the
// generator, its seeding, the stream keys or a distribution changes every
// result file, so it must show up here first (and then in the goldens,
// tests/sim/golden). The engine is also checked against an independent
// reimplementation of the published xoshiro256** step.
#include "fleetpick/core/rng.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <vector>

#include "fleetpick/core/distribution.h"

namespace fleetpick {
namespace {

// The reference xoshiro256** 1.0 of Blackman and Vigna, "Scrambled linear
// pseudorandom number generators" (2018), written out from the paper for
// this test only. The state is set directly, so the test vector below checks
// this reimplementation itself.
class ReferenceXoshiro256StarStar {
 public:
  explicit ReferenceXoshiro256StarStar(std::array<uint64_t, 4> state) : s_(state) {}

  uint64_t next() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::array<uint64_t, 4> s_;
};

// The reference splitmix64 mixing step (Steele, Lea, Flood 2014; the
// "splitmix64.c" of the xoshiro paper): state += golden gamma, then mix.
uint64_t reference_splitmix64_mix(uint64_t state_plus_gamma) {
  uint64_t z = state_plus_gamma;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Our seeding (rng.h): each state word is splitmix64 of the previous word,
// starting from the seed.
std::array<uint64_t, 4> our_seeding(uint64_t seed) {
  std::array<uint64_t, 4> s{};
  uint64_t x = seed;
  for (auto& word : s) {
    x = reference_splitmix64_mix(x + 0x9e3779b97f4a7c15ULL);
    word = x;
  }
  return s;
}

TEST(Rng, ReferenceReimplementationMatchesThePublishedStep) {
  // State {1, 2, 3, 4}: the first outputs follow by hand from the algorithm
  // (11520 = rotl(2 * 5, 7) * 9; the second output reads s[1] = 0).
  ReferenceXoshiro256StarStar ref({1, 2, 3, 4});
  EXPECT_EQ(ref.next(), 11520ULL);
  EXPECT_EQ(ref.next(), 0ULL);
  EXPECT_EQ(ref.next(), 1509978240ULL);
  EXPECT_EQ(ref.next(), 1215971899390074240ULL);
}

TEST(Rng, SplitMix64MatchesThePublishedFirstOutputs) {
  // The first outputs of the splitmix64 generator seeded with 0.
  EXPECT_EQ(splitmix64(0), 0xe220a8397b1dcdafULL);
  EXPECT_EQ(splitmix64(0x9e3779b97f4a7c15ULL), 0x6e789e6aa1b965f4ULL);
  for (uint64_t x : {0ULL, 1ULL, 42ULL, 0xffffffffffffffffULL})
    EXPECT_EQ(splitmix64(x), reference_splitmix64_mix(x + 0x9e3779b97f4a7c15ULL));
}

TEST(Rng, EngineIsXoshiro256StarStarOfTheSeededState) {
  for (uint64_t seed : {0ULL, 1ULL, 7ULL, 0xdeadbeefULL, 0xffffffffffffffffULL}) {
    SCOPED_TRACE(seed);
    Rng rng(seed);
    ReferenceXoshiro256StarStar ref(our_seeding(seed));
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(rng.next_u64(), ref.next()) << "output " << i;
  }
}

TEST(Rng, MatchesPinnedSequence) {
  Rng rng(0);
  const std::vector<uint64_t> expected = {0x1a70a846bd9cc2a9ULL, 0x6a0ef250cd2b9e80ULL,
                                          0x61325a7589c2ff27ULL, 0x21ccf8536a2bb70aULL,
                                          0x819e29b2912a393fULL, 0xaf81c73f22f06ce3ULL};
  for (uint64_t e : expected) EXPECT_EQ(rng.next_u64(), e);
}

TEST(Rng, KeyedStreamsArePinned) {
  // The key derivation (master seed, kind, entity) is part of the pinned
  // behaviour: it decides what every robot, picker and order draws.
  Rng robot(42, StreamKind::kRobot, 7);
  for (uint64_t e :
       {0x20512b8ce7ccddd4ULL, 0xaa68e3732e22dcdaULL, 0xb709c5bc181027deULL, 0x05d5fb742f229f3dULL})
    EXPECT_EQ(robot.next_u64(), e);
  Rng content(1, StreamKind::kOrderContent, 0);
  for (uint64_t e :
       {0x38f74fb26c43352bULL, 0x8b3626e3c5dca8a3ULL, 0x0b58d167ebedbd5eULL, 0xfdd8f44185a75c4dULL})
    EXPECT_EQ(content.next_u64(), e);
}

TEST(Rng, SameKeyGivesSameStream) {
  Rng a(42, StreamKind::kRobot, 7);
  Rng b(42, StreamKind::kRobot, 7);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
}

TEST(Rng, StreamsDifferByKindAndEntity) {
  Rng robot7(42, StreamKind::kRobot, 7);
  Rng robot8(42, StreamKind::kRobot, 8);
  Rng picker7(42, StreamKind::kPicker, 7);
  const uint64_t x = robot7.next_u64();
  EXPECT_NE(x, robot8.next_u64());
  EXPECT_NE(x, picker7.next_u64());
}

TEST(Rng, UniformsArePinnedAndUseTheTop53Bits) {
  Rng rng(1);
  for (double e :
       {0x1.8b107c6e16124p-1, 0x1.0dba5c07b8fcp-7, 0x1.346f833a4f2e4p-3, 0x1.c0a4eafaccf5fp-1})
    EXPECT_EQ(rng.uniform01(), e);
  // uniform_open0 is uniform01 shifted up by one 2^-53 step, from the same bits.
  Rng open(1);
  for (double e :
       {0x1.8b107c6e16125p-1, 0x1.0dba5c07b9p-7, 0x1.346f833a4f2e8p-3, 0x1.c0a4eafaccf6p-1})
    EXPECT_EQ(open.uniform_open0(), e);
  Rng raw(1), u(1);
  for (int i = 0; i < 100; ++i)
    EXPECT_EQ(u.uniform01(), static_cast<double>(raw.next_u64() >> 11) * 0x1.0p-53);
}

TEST(Rng, UniformIntIsPinned) {
  Rng rng(3);
  for (int64_t e : {1, 3, 6, 4, 1, 4, 2, 4, 1, 3}) EXPECT_EQ(rng.uniform_int(1, 6), e);
  Rng full(3);
  for (int64_t e :
       {INT64_C(1930429320401078424), INT64_C(7936638458964688406), INT64_C(-2197797272861133256)})
    EXPECT_EQ(full.uniform_int(INT64_MIN, INT64_MAX), e);
}

TEST(Rng, NormalIsPinned) {
  Rng rng(5);
  for (double e :
       {0x1.1b4472d4fda74p-1, -0x1.542b5b48cbc3bp-2, -0x1.73b42e1983a75p-3, 0x1.38fc4b9c827ccp+1})
    EXPECT_EQ(rng.normal(), e);
}

// The distributions for fixed seeds, bit for bit: these go through libm
// (log, exp, sqrt), so a libm or contraction (FMA) change shows up here.
TEST(Distribution, ContinuousSamplesArePinned) {
  auto draws = [](const ContinuousDist& d, int n) {
    Rng rng(11);
    std::vector<double> out;
    for (int i = 0; i < n; ++i) out.push_back(sample(d, rng));
    return out;
  };
  EXPECT_EQ(draws(Exponential{5}, 3),
            (std::vector<double>{0x1.34f030e0b8b76p-3, 0x1.01362fc56bc67p+1, 0x1.378387d59afp+2}));
  EXPECT_EQ(
      draws(Lognormal{10, 5}, 3),
      (std::vector<double>{0x1.240cac82af9e7p+3, 0x1.204cc5969083bp+3, 0x1.e756fb62e4d6ep+2}));
  EXPECT_EQ(
      draws(Triangular{1, 2, 6}, 3),
      (std::vector<double>{0x1.4ea88b6a5f422p+2, 0x1.b6b0ad26f33e1p+1, 0x1.3c7441f8c5c91p+1}));
  EXPECT_EQ(
      draws(Uniform{2, 6}, 3),
      (std::vector<double>{0x1.786452cb6af02p+2, 0x1.2b4700e52ce33p+2, 0x1.c16a88110cca9p+1}));
  Rng rng(11);
  std::vector<int64_t> ms;
  for (int i = 0; i < 4; ++i) ms.push_back(sample_duration(Lognormal{6, 3}, rng).count());
  EXPECT_EQ(ms, (std::vector<int64_t>{5476, 5406, 4569, 3348}));
}

TEST(Distribution, DiscreteSamplesArePinned) {
  auto draws = [](const DiscreteDist& d, int n) {
    Rng rng(9);
    std::vector<int64_t> out;
    for (int i = 0; i < n; ++i) out.push_back(sample(d, rng));
    return out;
  };
  EXPECT_EQ(draws(GeometricCount{2.5, 1}, 10),
            (std::vector<int64_t>{1, 2, 1, 2, 1, 4, 3, 3, 3, 5}));
  EXPECT_EQ(draws(PoissonCount{3.0, 0}, 10), (std::vector<int64_t>{5, 2, 3, 4, 3, 4, 4, 3, 1, 4}));
  // A mean above 30 goes through the split into exact pieces.
  EXPECT_EQ(draws(PoissonCount{75.0, 2}, 5), (std::vector<int64_t>{78, 72, 78, 81, 83}));
  EXPECT_EQ(draws(UniformCount{1, 5}, 10), (std::vector<int64_t>{5, 2, 4, 3, 5, 1, 2, 2, 2, 1}));
}

TEST(Rng, Uniform01InRange) {
  Rng rng(1);
  double sum = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.005);
}

TEST(Rng, UniformIntCoversRangeWithoutBias) {
  Rng rng(3);
  std::vector<int> counts(6, 0);
  const int n = 60000;
  for (int i = 0; i < n; ++i) {
    const int64_t v = rng.uniform_int(1, 6);
    ASSERT_GE(v, 1);
    ASSERT_LE(v, 6);
    ++counts[static_cast<size_t>(v - 1)];
  }
  for (int c : counts) EXPECT_NEAR(c, n / 6.0, 400);
}

TEST(Rng, NormalHasUnitMoments) {
  Rng rng(5);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double z = rng.normal();
    sum += z;
    sum2 += z * z;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.02);
}

}  // namespace
}  // namespace fleetpick
