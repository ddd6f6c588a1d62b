#include "fleetpick/live/site_clock.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace fleetpick::live {

SiteClock::SiteClock(Steady::time_point start, int64_t start_epoch_ms, double speed)
    : start_(start), start_epoch_ms_(start_epoch_ms), speed_(speed) {}

Result<SiteClock> SiteClock::create(double speed, std::optional<int64_t> not_before_epoch_ms) {
  if (!std::isfinite(speed) || speed < kMinSpeed || speed > kMaxSpeed)
    return Error{fmt::format("--speed: expected a factor from {} to {}, got {}", kMinSpeed,
                             kMaxSpeed, speed)};
  const auto epoch = std::chrono::duration_cast<std::chrono::milliseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
  return SiteClock(Steady::now(),
                   not_before_epoch_ms ? std::max(epoch, *not_before_epoch_ms + 1) : epoch, speed);
}

Millis SiteClock::site_time(Steady::time_point at) const {
  if (at <= start_) return Millis{0};
  const auto elapsed_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(at - start_).count();
  // long double keeps the product exact enough for years of site time.
  const long double site_ms = static_cast<long double>(elapsed_ns) * speed_ / 1e6L;
  return Millis{static_cast<int64_t>(std::floor(site_ms))};
}

SiteClock::Steady::time_point SiteClock::wall_time(Millis site) const {
  if (site.count() <= 0) return start_;
  const long double wall_ns = static_cast<long double>(site.count()) * 1e6L / speed_;
  // Rounded up (and 1 ns more against rounding in site_time): waiting until
  // then, the site has reached `site`.
  return start_ + std::chrono::nanoseconds(static_cast<int64_t>(std::ceil(wall_ns)) + 1);
}

}  // namespace fleetpick::live
