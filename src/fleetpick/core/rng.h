// Random streams and our own distributions.
//
// Every entity draws from its own stream, derived from a stable key
// (master seed, stream kind, entity id), so adding a robot never shifts the
// numbers another robot sees. std::*_distribution is not used anywhere: its
// output differs between standard libraries. The engine is xoshiro256**,
// seeded through splitmix64.
#pragma once

#include <cstdint>

namespace fleetpick {

constexpr uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

enum class StreamKind : uint32_t {
  kOrderArrivals = 1,
  kOrderContent = 2,
  kRobot = 3,
  kPicker = 4,
  kStation = 5,
  kSlotting = 6,
  kLayout = 7,
  kReplication = 8,
};

class Rng {
 public:
  explicit Rng(uint64_t seed);
  Rng(uint64_t master_seed, StreamKind kind, uint64_t entity);

  uint64_t next_u64();
  // Uniform on [0, 1) with 53 random bits.
  double uniform01();
  // Uniform on (0, 1]: safe for log().
  double uniform_open0();
  // Uniform integer in [lo, hi]; REQUIRES lo <= hi. Unbiased (Lemire).
  int64_t uniform_int(int64_t lo, int64_t hi);
  // Standard normal (Marsaglia polar method, our own code).
  double normal();

 private:
  uint64_t s_[4];
  bool has_spare_normal_ = false;
  double spare_normal_ = 0.0;
};

}  // namespace fleetpick
