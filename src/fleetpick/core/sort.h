// Ascending sorts of the large numeric samples a run produces (dwell and
// cycle times: 10^5-10^6 values, sorted for their percentiles), by an LSD
// radix sort of the values' bits: the result is std::sort's (for doubles,
// equal values are the same bits, but for -0 and +0, which compare and add
// alike), in linear time. Small or already sorted inputs take the short way.
// NaN is not expected.
#pragma once

#include <cstdint>
#include <vector>

namespace fleetpick {

void sort_ascending(std::vector<int64_t>& values);
void sort_ascending(std::vector<double>& values);

}  // namespace fleetpick
