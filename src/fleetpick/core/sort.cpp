#include "fleetpick/core/sort.h"

#include <algorithm>
#include <bit>
#include <utility>

namespace fleetpick {

namespace {

constexpr uint64_t kSign = uint64_t{1} << 63;
constexpr size_t kSmall = 4096;  // below it std::sort is as quick

// Sorts unsigned keys, 11 bits a pass; a pass whose digit every key shares
// is skipped (the high digits of small times).
void radix_sort(std::vector<uint64_t>& keys) {
  constexpr int kBits = 11;
  constexpr size_t kBuckets = size_t{1} << kBits;
  std::vector<uint64_t> spare(keys.size());
  std::vector<size_t> count(kBuckets);
  for (int shift = 0; shift < 64; shift += kBits) {
    std::fill(count.begin(), count.end(), 0);
    for (const uint64_t k : keys) ++count[(k >> shift) & (kBuckets - 1)];
    if (count[(keys[0] >> shift) & (kBuckets - 1)] == keys.size()) continue;
    size_t offset = 0;
    for (size_t& c : count) offset += std::exchange(c, offset);
    for (const uint64_t k : keys) spare[count[(k >> shift) & (kBuckets - 1)]++] = k;
    keys.swap(spare);
  }
}

}  // namespace

void sort_ascending(std::vector<int64_t>& values) {
  if (std::is_sorted(values.begin(), values.end())) return;
  if (values.size() < kSmall) {
    std::sort(values.begin(), values.end());
    return;
  }
  // Two's complement in unsigned order: flip the sign bit.
  std::vector<uint64_t> keys(values.size());
  for (size_t i = 0; i < values.size(); ++i) keys[i] = static_cast<uint64_t>(values[i]) ^ kSign;
  radix_sort(keys);
  for (size_t i = 0; i < values.size(); ++i) values[i] = static_cast<int64_t>(keys[i] ^ kSign);
}

void sort_ascending(std::vector<double>& values) {
  if (std::is_sorted(values.begin(), values.end())) return;
  if (values.size() < kSmall) {
    std::sort(values.begin(), values.end());
    return;
  }
  // IEEE order in unsigned order: flip every bit of a negative value, only
  // the sign bit of the others.
  std::vector<uint64_t> keys(values.size());
  for (size_t i = 0; i < values.size(); ++i) {
    const uint64_t bits = std::bit_cast<uint64_t>(values[i]);
    keys[i] = (bits & kSign) ? ~bits : bits | kSign;
  }
  radix_sort(keys);
  for (size_t i = 0; i < values.size(); ++i) {
    const uint64_t k = keys[i];
    values[i] = std::bit_cast<double>((k & kSign) ? k & ~kSign : ~k);
  }
}

}  // namespace fleetpick
