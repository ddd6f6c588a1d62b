// The CLI's progress reporting (on a terminal and as log lines) with a fake
// clock, and its wall- and simulated-time formats.
#include "progress.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace fleetpick::cli {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using ::testing::Not;

// A FILE* whose content the test reads back.
class Capture {
 public:
  Capture() : file_(std::tmpfile()) {}
  ~Capture() { std::fclose(file_); }
  std::FILE* file() const { return file_; }
  std::string text() const {
    std::fflush(file_);
    std::rewind(file_);
    std::string out;
    for (int c; (c = std::fgetc(file_)) != EOF;) out += static_cast<char>(c);
    return out;
  }

 private:
  std::FILE* file_;
};

TEST(Progress, LogModeWritesALineEveryFiveSecondsAndNothingForShortPhases) {
  Capture out;
  std::chrono::steady_clock::time_point now{};
  {
    Progress p(
        "simulating",
        [](double f) {
          return format_sim_time(Millis{static_cast<int64_t>(f * 8 * 3'600'000)}) + " of 8h";
        },
        Progress::Mode::kLog, out.file(), [&] { return now; });
    now += 1s;
    p.update(0.1);
    now += 3s;
    p.update(0.2);
    EXPECT_EQ(out.text(), "");  // 4 s in: still a short phase
    now += 1500ms;
    p.update(0.42);
    now += 2s;
    p.update(0.5);  // 2 s after the last line
    now += 3s;
    p.update(0.75);
  }
  EXPECT_EQ(out.text(), "simulating: 42% (3h21min of 8h)\nsimulating: 75% (6h of 8h)\n");
}

TEST(Progress, TerminalModeRewritesOneLineAndErasesIt) {
  Capture out;
  std::chrono::steady_clock::time_point now{};
  {
    Progress p("building site", nullptr, Progress::Mode::kTerminal, out.file(),
               [&] { return now; });
    p.update(0.5);
    now += 10ms;
    p.update(0.6);  // too soon to redraw
    now += 200ms;
    p.update(1.0);
  }
  const std::string text = out.text();
  EXPECT_THAT(text, HasSubstr("\rbuilding site [####################....................]  50%"));
  EXPECT_THAT(text, Not(HasSubstr(" 60%")));
  EXPECT_THAT(text, HasSubstr("100%"));
  EXPECT_EQ(text.substr(text.size() - 4), "\r\x1b[K");
}

TEST(Progress, OffModeWritesNothing) {
  Capture out;
  {
    Progress p("x", nullptr, Progress::Mode::kOff, out.file(),
               [] { return std::chrono::steady_clock::time_point{}; });
    p.update(0.5);
  }
  EXPECT_EQ(out.text(), "");
}

TEST(Format, WallTimesUseMillisecondsWhenShort) {
  EXPECT_EQ(format_wall_time(350us), "0.35 ms");
  EXPECT_EQ(format_wall_time(0ns), "0.00 ms");
  EXPECT_EQ(format_wall_time(12ms), "12 ms");
  EXPECT_EQ(format_wall_time(12'400us), "12 ms");
  EXPECT_EQ(format_wall_time(285ms), "285 ms");
  EXPECT_EQ(format_wall_time(9876ms), "9 876 ms");
  EXPECT_EQ(format_wall_time(12'340ms), "12.3 s");
  EXPECT_EQ(format_wall_time(245s), "4 min 05 s");
  EXPECT_EQ(format_wall_time(2h + 3min), "2 h 03 min");
}

TEST(Format, DigitsAndSimulatedTimes) {
  EXPECT_EQ(group_digits(0), "0");
  EXPECT_EQ(group_digits(999), "999");
  EXPECT_EQ(group_digits(1000), "1 000");
  EXPECT_EQ(group_digits(1234567), "1 234 567");
  EXPECT_EQ(format_sim_time(Millis{42'900}), "42s");
  EXPECT_EQ(format_sim_time(Millis{45 * 60'000}), "45min");
  EXPECT_EQ(format_sim_time(Millis{(3 * 60 + 22) * 60'000 + 5}), "3h22min");
  EXPECT_EQ(format_sim_time(Millis{8 * 3'600'000}), "8h");
}

}  // namespace
}  // namespace fleetpick::cli
