// Progress of the long phases (site build, simulation, compare runs) on
// stderr, and the CLI's formats for wall and simulated time.
//
// On a terminal: one line rewritten in place (ninja-style), at most ten times
// a second, erased when the phase ends. Elsewhere (a log, a pipe, CI): a plain
// line "simulating: 42% (3h22min of 8h)" at most every 5 s, the first after
// 5 s, so short phases print nothing. Output files never hold wall times.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <mutex>
#include <string>

#include "fleetpick/core/time.h"

namespace fleetpick::cli {

// "0.35 ms", "12 ms", "9 876 ms", "12.3 s", "4 min 05 s", "2 h 03 min".
std::string format_wall_time(std::chrono::nanoseconds elapsed);
// "1 234 567".
std::string group_digits(uint64_t value);
// Simulated time, to the minute once past one: "42s", "45min", "3h22min", "8h".
std::string format_sim_time(Millis t);

class Progress {
 public:
  enum class Mode { kOff, kTerminal, kLog };
  using Clock = std::function<std::chrono::steady_clock::time_point()>;
  // Says where the phase is, after the percentage: "3h22min of 8h".
  using Detail = std::function<std::string(double fraction)>;

  // kTerminal when stderr is a terminal (and TERM is not "dumb"), else kLog.
  static Mode mode_for_stderr();

  explicit Progress(std::string label, Detail detail = nullptr);
  // For tests: a given mode, stream and clock.
  Progress(std::string label, Detail detail, Mode mode, std::FILE* out, Clock clock);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // fraction in [0, 1]. Thread-safe.
  void update(double fraction);

  static constexpr std::chrono::seconds kLogInterval{5};

 private:
  std::string label_;
  Detail detail_;
  Mode mode_;
  std::FILE* out_;
  Clock clock_;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point start_, last_;
  bool shown_ = false;
};

}  // namespace fleetpick::cli
