// Simulation and wall-clock durations are integer milliseconds (never double),
// so that runs are bit-for-bit reproducible. Conversions to seconds are for
// output only.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace fleetpick {

using Millis = std::chrono::duration<int64_t, std::milli>;

constexpr double to_seconds(Millis t) { return static_cast<double>(t.count()) / 1000.0; }

// Rounds to the nearest millisecond; REQUIRES: finite seconds.
constexpr Millis from_seconds(double seconds) {
  return Millis{static_cast<int64_t>(seconds * 1000.0 + (seconds >= 0 ? 0.5 : -0.5))};
}

// Milliseconds since 1970-01-01T00:00:00Z as RFC 3339 in UTC with
// milliseconds: 2023-11-14T22:13:20.123Z (what the API and error messages
// show people).
std::string format_utc_timestamp(Millis epoch);

}  // namespace fleetpick
