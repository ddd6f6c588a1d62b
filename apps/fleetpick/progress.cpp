#include "progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>

namespace fleetpick::cli {

std::string group_digits(uint64_t value) {
  std::string digits = std::to_string(value);
  std::string out;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ' ';
    out += digits[i];
  }
  return out;
}

std::string format_wall_time(std::chrono::nanoseconds elapsed) {
  const int64_t ns = std::max<int64_t>(0, elapsed.count());
  const int64_t ms = (ns + 500'000) / 1'000'000;
  // Below 1 ms, two decimals; up to 10 s, whole milliseconds: a fast run
  // shows "3 ms", not "0.00 s".
  if (ns < 1'000'000)
    return fmt::format("{}.{:02} ms", ns / 1'000'000, (ns + 5'000) / 10'000 % 100);
  if (ms < 10'000) return group_digits(static_cast<uint64_t>(ms)) + " ms";
  const int64_t tenths = (ms + 50) / 100;
  if (tenths < 600) return fmt::format("{}.{} s", tenths / 10, tenths % 10);
  const int64_t s = (ms + 500) / 1000;
  if (s < 3600) return fmt::format("{} min {:02} s", s / 60, s % 60);
  const int64_t min = (s + 30) / 60;
  return fmt::format("{} h {:02} min", min / 60, min % 60);
}

std::string format_sim_time(Millis t) {
  const int64_t ms = std::max<int64_t>(0, t.count());
  if (ms < 60'000) return fmt::format("{}s", ms / 1000);
  const int64_t min = ms / 60'000;
  if (min < 60) return fmt::format("{}min", min);
  if (min % 60 == 0) return fmt::format("{}h", min / 60);
  return fmt::format("{}h{}min", min / 60, min % 60);
}

Progress::Mode Progress::mode_for_stderr() {
  const char* term = std::getenv("TERM");
  if (isatty(STDERR_FILENO) && term && std::string(term) != "dumb") return Mode::kTerminal;
  return Mode::kLog;
}

Progress::Progress(std::string label, Detail detail)
    : Progress(std::move(label), std::move(detail), mode_for_stderr(), stderr,
               [] { return std::chrono::steady_clock::now(); }) {}

Progress::Progress(std::string label, Detail detail, Mode mode, std::FILE* out, Clock clock)
    : label_(std::move(label)),
      detail_(std::move(detail)),
      mode_(mode),
      out_(out),
      clock_(std::move(clock)),
      start_(clock_()),
      last_(start_) {}

Progress::~Progress() {
  if (mode_ == Mode::kTerminal && shown_) {
    std::fprintf(out_, "\r\x1b[K");
    std::fflush(out_);
  }
}

void Progress::update(double fraction) {
  if (mode_ == Mode::kOff) return;
  fraction = std::clamp(fraction, 0.0, 1.0);
  std::lock_guard lock(mutex_);
  const auto now = clock_();
  const auto detail = [&] { return detail_ ? " (" + detail_(fraction) + ")" : std::string(); };
  if (mode_ == Mode::kTerminal) {
    if (shown_ && fraction < 1.0 && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    shown_ = true;
    constexpr int kWidth = 40;
    const int filled = static_cast<int>(fraction * kWidth);
    std::fprintf(out_, "\r%s [%s%s] %3.0f%%%s\x1b[K", label_.c_str(),
                 std::string(static_cast<size_t>(filled), '#').c_str(),
                 std::string(static_cast<size_t>(kWidth - filled), '.').c_str(), 100 * fraction,
                 detail().c_str());
    std::fflush(out_);
    return;
  }
  // Log mode: the first line only once the phase has run for a while.
  if (now - last_ < kLogInterval) return;
  last_ = now;
  std::fprintf(out_, "%s: %.0f%%%s\n", label_.c_str(), 100 * fraction, detail().c_str());
  std::fflush(out_);
}

}  // namespace fleetpick::cli
