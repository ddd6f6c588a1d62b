#include "fleetpick/vda5050/latency.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace fleetpick::vda5050 {

namespace {
// Reads exactly `n` digits at text[at...]; nullopt otherwise.
std::optional<int> digits(std::string_view text, size_t at, size_t n) {
  if (at + n > text.size()) return std::nullopt;
  int v = 0;
  for (size_t i = at; i < at + n; ++i) {
    if (text[i] < '0' || text[i] > '9') return std::nullopt;
    v = v * 10 + (text[i] - '0');
  }
  return v;
}
}  // namespace

std::optional<std::chrono::system_clock::time_point> parse_iso8601_utc(std::string_view t) {
  using namespace std::chrono;
  const auto y = digits(t, 0, 4), mo = digits(t, 5, 2), d = digits(t, 8, 2), h = digits(t, 11, 2),
             mi = digits(t, 14, 2), s = digits(t, 17, 2);
  if (!y || !mo || !d || !h || !mi || !s || t.size() < 20 || t[4] != '-' || t[7] != '-' ||
      (t[10] != 'T' && t[10] != 't') || t[13] != ':' || t[16] != ':')
    return std::nullopt;
  const year_month_day ymd{year{*y}, month{static_cast<unsigned>(*mo)},
                           day{static_cast<unsigned>(*d)}};
  if (!ymd.ok() || *h > 23 || *mi > 59 || *s > 60) return std::nullopt;
  size_t at = 19;
  int64_t micros = 0;
  if (at < t.size() && (t[at] == '.' || t[at] == ',')) {
    ++at;
    int64_t scale = 100'000;
    const size_t begin = at;
    while (at < t.size() && t[at] >= '0' && t[at] <= '9') {
      micros += (t[at] - '0') * scale;
      scale /= 10;
      ++at;
    }
    if (at == begin) return std::nullopt;
  }
  int offset_min = 0;
  if (at < t.size() && (t[at] == 'Z' || t[at] == 'z')) {
    ++at;
  } else if (at < t.size() && (t[at] == '+' || t[at] == '-')) {
    const auto oh = digits(t, at + 1, 2), om = digits(t, at + 4, 2);
    if (!oh || !om || at + 3 >= t.size() || t[at + 3] != ':') return std::nullopt;
    offset_min = (t[at] == '+' ? 1 : -1) * (*oh * 60 + *om);
    at += 6;
  } else {
    return std::nullopt;
  }
  if (at != t.size()) return std::nullopt;
  return system_clock::time_point{duration_cast<system_clock::duration>(
      sys_days{ymd}.time_since_epoch() + hours{*h} + minutes{*mi - offset_min} + seconds{*s} +
      microseconds{micros})};
}

double LatencySamples::percentile_ms(double q) const {
  if (samples_.empty()) return 0;
  std::vector<int64_t> v = samples_;
  const double rank = std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size()));
  const size_t k = static_cast<size_t>(std::max(1.0, rank)) - 1;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return static_cast<double>(v[k]) / 1000.0;
}

std::string LatencySamples::summary(std::string_view what) const {
  return fmt::format("{} p50 {:.1f} ms p99 {:.1f} ms (n={})", what, percentile_ms(0.5),
                     percentile_ms(0.99), count());
}

}  // namespace fleetpick::vda5050
