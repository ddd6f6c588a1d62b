// Command latency as a vehicle sees it: the receipt wall time minus the
// header's timestamp (both on the same machine clock). `fleetpick agv-sim`
// records one sample per order and instantActions message and prints
// "command latency p50 X ms p99 Y ms (n=N)" at the end.
//
//   auto sent = parse_iso8601_utc(order.header.timestamp);   // nullopt: malformed
//   LatencySamples l;  l.add(receipt - *sent);  l.percentile(0.99);
//
// Timestamps: "YYYY-MM-DDTHH:MM:SS[.fraction]Z" (what our HeaderStamper and
// JavaScript's toISOString() write) or with a "+HH:MM"/"-HH:MM" offset.
// Pure, no I/O.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fleetpick::vda5050 {

std::optional<std::chrono::system_clock::time_point> parse_iso8601_utc(std::string_view text);

class LatencySamples {
 public:
  void add(std::chrono::microseconds latency) { samples_.push_back(latency.count()); }
  size_t count() const { return samples_.size(); }
  // The q-quantile (0..1, nearest rank) in milliseconds; 0 without samples.
  double percentile_ms(double q) const;
  // "command latency p50 X ms p99 Y ms (n=N)"; "n=0" without samples.
  std::string summary(std::string_view what) const;

 private:
  std::vector<int64_t> samples_;  // microseconds
};

}  // namespace fleetpick::vda5050
