// The acceptance test of the run-folder commit protocol: SIGINT at any moment
// of `simulate --out D` leaves D holding either the previous complete run or
// the new complete run, never a mix, and no temporaries.
//
// Run A (with the event log, so it has events.csv) is written to D once. Then
// run B (other settings, no events.csv) is started into a fresh copy of A's D
// again and again and sent SIGINT at 20 moments spread evenly from 0 to 1.5x
// B's measured duration; the moments are sampled, not waited for: the test
// waits for the child with waitpid.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>

#include "cli_runner.h"
#include "process.h"

namespace fleetpick {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using clitest::CliRun;
using clitest::FolderState;

std::string describe(const FolderState& state) {
  std::string out;
  for (const auto& [name, content] : state)
    out += " " + name + "(" + std::to_string(content.size()) + " B)";
  return out;
}

class RunInterrupt : public clitest::CliTest {
 protected:
  std::vector<std::string> simulate_args(const std::string& dir,
                                         const std::vector<std::string>& sets) const {
    std::vector<std::string> args = {FLEETPICK_BIN, "simulate", "-q", "--scenario",
                                     scenario_,     "--out",    dir};
    for (const auto& s : sets) {
      args.emplace_back("--set");
      args.push_back(s);
    }
    return args;
  }
  void SetUp() override {
    CliTest::SetUp();
    scenario_ =
        write("s.yaml",
              "name: interrupt\nlayout:\n  generate:\n    aisles: 8\n    bays_per_side: 20\n"
              "robots:\n  count: 20\npickers:\n  count: 8\n");
  }
  std::string scenario_;
};

TEST_F(RunInterrupt, SigintAtAnyMomentLeavesOneCompleteRun) {
  const fs::path d = dir_ / "D";
  const std::vector<std::string> a_sets = {"shift=4h", "output.event_log=true"};
  const std::vector<std::string> b_sets = {"shift=8h", "robots.count=24"};

  // Run A, complete, plus a file of the user's that must survive everything.
  ASSERT_EQ(clitest::wait_for(clitest::spawn(simulate_args(d.string(), a_sets))), 0);
  std::ofstream(d / "notes.txt") << "the user's\n";
  const FolderState a = clitest::read_folder(d);
  ASSERT_TRUE(a.count("events.csv") && a.count("manifest.json")) << describe(a);

  // Run B, complete, elsewhere: the same bytes it would leave in D. Timed to
  // place the moments.
  // Twice, the second over the first's files as in the rounds below; the
  // longer of the two counts.
  const fs::path e = dir_ / "E";
  Clock::duration b_duration{};
  for (int i = 0; i < 2; ++i) {
    const auto b_start = Clock::now();
    ASSERT_EQ(clitest::wait_for(clitest::spawn(simulate_args(e.string(), b_sets))), 0);
    b_duration = std::max(b_duration, Clock::now() - b_start);
  }
  std::ofstream(e / "notes.txt") << "the user's\n";
  const FolderState b = clitest::read_folder(e);
  ASSERT_FALSE(b.count("events.csv")) << describe(b);
  ASSERT_NE(a.at("manifest.json"), b.at("manifest.json"));

  constexpr int kMoments = 20;
  int left_a = 0, left_b = 0, interrupted = 0;
  for (int i = 0; i <= kMoments; ++i) {
    // Moment i of 0..19 is i/19 of 1.5 x B's duration; the last round sends
    // no signal at all and must complete B.
    const bool signal = i < kMoments;
    const auto moment =
        std::chrono::duration_cast<Clock::duration>(b_duration * 1.5 * i / (kMoments - 1));
    SCOPED_TRACE(
        signal ? "SIGINT after " +
                     std::to_string(
                         std::chrono::duration_cast<std::chrono::milliseconds>(moment).count()) +
                     " ms"
               : std::string("no signal"));
    clitest::write_folder(d, a);
    const auto start = Clock::now();
    const pid_t pid = clitest::spawn(simulate_args(d.string(), b_sets));
    ASSERT_GT(pid, 0);
    if (signal) {
      std::this_thread::sleep_until(start + moment);
      kill(pid, SIGINT);
    }
    const int status = clitest::wait_for(pid);
    // Killed before our handler was installed, interrupted (130) or finished.
    const bool died_of_sigint = WIFSIGNALED(status) && WTERMSIG(status) == SIGINT;
    const bool exited =
        WIFEXITED(status) && (WEXITSTATUS(status) == 0 || WEXITSTATUS(status) == 130);
    EXPECT_TRUE(died_of_sigint || exited) << "status " << status;
    if (died_of_sigint || (WIFEXITED(status) && WEXITSTATUS(status) == 130)) ++interrupted;

    const FolderState now = clitest::read_folder(d);
    for (const auto& [name, content] : now)
      EXPECT_EQ(name.find(".fleetpick-tmp."), std::string::npos) << "temporary left: " << name;
    const bool is_a = now == a, is_b = now == b;
    EXPECT_TRUE(is_a || is_b) << "neither run A nor run B:" << describe(now);
    left_a += is_a;
    left_b += is_b;
    if (!signal) {
      EXPECT_TRUE(is_b);
    }
    const CliRun verify = run("verify-run " + d.string());
    EXPECT_EQ(verify.exit_code, 0) << verify.err;
  }
  // The first moments come before B can possibly commit.
  EXPECT_GT(left_a, 0);
  EXPECT_GT(interrupted, 0);
  std::cout << "B took "
            << std::chrono::duration_cast<std::chrono::milliseconds>(b_duration).count()
            << " ms; after SIGINT: " << left_a << " x run A, " << left_b - 1 << " x run B ("
            << interrupted << " interrupted)\n";
}

}  // namespace
}  // namespace fleetpick
