// The live site's clock. Site time starts at 0 when the server starts and
// runs `speed` times as fast as the wall clock (speed 1: real time; 60: a
// simulated hour a minute). It maps to the Unix epoch through the wall time
// at start, so that the API can speak ISO 8601 timestamps.
//
// Site time is integer milliseconds (core/time.h): the controller and the
// world never see a double. The speed factor itself is a double, used only
// to turn an elapsed steady-clock duration into site milliseconds (rounded
// down, so the site never runs ahead of the wall clock).
//
// Thread safety: immutable after construction; all members are const.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>

#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"

namespace fleetpick::live {

class SiteClock {
 public:
  using Steady = std::chrono::steady_clock;

  // REQUIRES: speed finite and in [kMinSpeed, kMaxSpeed] (create() checks).
  SiteClock(Steady::time_point start, int64_t start_epoch_ms, double speed);
  // The clock started now; an error names the speed and the allowed range.
  // `not_before_epoch_ms`: the newest time the site wrote before (a
  // restart's store): the clock starts just after it if the wall clock is
  // behind it, as it is after a run at a speed above 1, so that site time
  // never goes back across a restart.
  static Result<SiteClock> create(double speed,
                                  std::optional<int64_t> not_before_epoch_ms = std::nullopt);

  static constexpr double kMinSpeed = 0.01;
  static constexpr double kMaxSpeed = 100000.0;

  double speed() const { return speed_; }
  // Site time at a steady-clock instant (0 before the start).
  Millis site_time(Steady::time_point at) const;
  Millis now() const { return site_time(Steady::now()); }
  // The steady-clock instant when site time reaches `site` (for waiting).
  Steady::time_point wall_time(Millis site) const;
  // Milliseconds since the Unix epoch of a site time, as the API shows it.
  int64_t epoch_ms(Millis site) const { return start_epoch_ms_ + site.count(); }
  // The site time of an epoch timestamp (may be negative: before the start).
  Millis site_from_epoch(int64_t epoch_ms) const { return Millis{epoch_ms - start_epoch_ms_}; }

 private:
  Steady::time_point start_;
  int64_t start_epoch_ms_ = 0;
  double speed_ = 1.0;
};

}  // namespace fleetpick::live
