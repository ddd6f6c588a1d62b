// Runs the real fleetpick binary (FLEETPICK_BIN): `simulate` and `compare`
// on good and broken scenarios, checking exit codes, messages and that the
// written files are byte-identical across runs and thread counts.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli_runner.h"

namespace fleetpick {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

using clitest::CliRun;
using clitest::slurp;

class SimulateCli : public clitest::CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    small_ = write(
        "small.yaml",
        "name: cli-small\nshift: 1h\nlayout:\n  generate:\n    aisles: 4\n    bays_per_side: 10\n"
        "orders:\n  rate_per_hour: 150\nrobots:\n  count: 6\npickers:\n  count: 2\n");
  }
  std::filesystem::path file(const std::string& name) const { return dir_ / name; }
  std::string small_;
};

TEST_F(SimulateCli, UnknownScenarioKeyNamesFileLineAndKeyAndFails) {
  const std::string bad = write("bad.yaml", "robots:\n  count: 3\npolicy:\n  max_dwel: 60s\n");
  const CliRun r = run("simulate --scenario " + bad);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(bad + ":4:3: policy.max_dwel: unknown key"));
}

TEST_F(SimulateCli, BadOverrideAndMissingFileFail) {
  CliRun r = run("simulate --set robots.count=lots");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(
      r.err,
      HasSubstr(
          "--set robots.count=lots: robots.count: expected an integer in 1..100000, got 'lots'"));
  r = run("simulate --scenario " + path("nope.yaml"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("nope.yaml: cannot open file"));
  r = run("simulate --no-such-flag");
  EXPECT_EQ(r.exit_code, 2);  // a usage error
}

TEST_F(SimulateCli, PrintScenarioShowsResolvedKeys) {
  const CliRun r = run("simulate --print-scenario --set policy.max_dwell=2min");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("max_dwell: 2min"));
  EXPECT_THAT(r.out, HasSubstr("rule: ratio"));
}

// The summary's policy line says what the run used: the fixed max_dwell, or
// the adaptive limit's rule and bounds (docs/dwell-policy.md); its first
// line names the command that ran.
TEST_F(SimulateCli, SummaryNamesTheCommandAndTheDwellLimitInForce) {
  CliRun r = run("simulate --scenario " + small_ + " --set policy.max_dwell=1min");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("fleetpick simulate: cli-small"));
  EXPECT_THAT(r.out, HasSubstr("\npolicy: skip after 1min to ratio (skipped_last), radius 10 m\n"));
  r = run("simulate --scenario " + small_ +
          " --set policy.max_dwell=1min --set policy.adaptive_max_dwell=true"
          " --set policy.adaptive.min_dwell=30s --set policy.adaptive.wait_multiple=1.5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("\npolicy: skip after an adaptive limit (1.5 x the expected picker "
                               "wait, picker cycle 40s, within 30s..5min) to ratio (skipped_last), "
                               "radius 10 m\n"));
  // serve --out closes with the same table, headed by serve. Its tokens and
  // store go to the test's folder; 10 min of site time at --speed 1000 take
  // 0.6 s.
  r = run("serve --port 0 --scenario " + small_ + " --speed 1000 --duration 10min --out " +
          path("live") + " --state-dir " + path("state"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("\nfleetpick serve: cli-small"));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("fleetpick simulate")));
}

// An orders CSV whose orders all come after the shift gives a valid, empty
// run (exit 0), and a warning naming the file, the shift and the first
// release; some after it, a warning counting them; none, no warning.
TEST_F(SimulateCli, OrdersAllReleasedAfterTheShiftAreWarnedAbout) {
  const std::string late = write("late.csv",
                                 "order_id,release_s,sku,quantity\nB,9000,SKU000002,1\n"
                                 "A,7200,SKU000001,1\n");
  const std::string csv_scenario =
      "shift: 1h\nlayout:\n  generate:\n    aisles: 4\n    bays_per_side: 10\n"
      "orders:\n  source: csv\n  csv: ";
  const std::string scenario = write("late.yaml", csv_scenario + late + "\n");
  CliRun r = run("simulate -q --scenario " + scenario);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("warning: orders.csv " + late +
                               ": no order is released within the shift (1h): the first release "
                               "is at 2h (release_s 7200); the run has no orders"));
  // compare and sweep run the same scenario: the same warning, once.
  r = run("compare -n 1 --policies next_in_sequence --scenario " + scenario);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("warning: orders.csv " + late));
  r = run("sweep -n 1 --grid pickers.count=2,3 --scenario " + scenario);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("warning:"), r.err.rfind("warning:")) << r.err;
  EXPECT_THAT(r.err, HasSubstr("warning: orders.csv " + late));

  // Two lines of A, one order: counted once.
  const std::string some_late = write("some-late.csv",
                                      "order_id,release_s,sku,quantity\nA,7200,SKU000001,1\n"
                                      "B,3599,SKU000002,1\nA,7200,SKU000003,1\n"
                                      "C,5400,SKU000002,1\n");
  r = run("simulate -q --scenario " + write("some-late.yaml", csv_scenario + some_late + "\n"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("warning: orders.csv " + some_late +
                               ": 2 of its 3 orders are released after the shift (1h) and are "
                               "left out: the last release is at 2h (release_s 7200)"));
  const std::string one_late = write("one-late.csv",
                                     "order_id,release_s,sku,quantity\nA,7200,SKU000001,1\n"
                                     "B,3599,SKU000002,1\n");
  r = run("simulate -q --scenario " + write("one-late.yaml", csv_scenario + one_late + "\n"));
  EXPECT_THAT(r.err, HasSubstr(": 1 of its 2 orders is released after the shift (1h) and is left "
                               "out"));
  const std::string in_shift = write("in-shift.csv",
                                     "order_id,release_s,sku,quantity\nA,0,SKU000001,1\n"
                                     "B,3599,SKU000002,1\n");
  r = run("simulate -q --scenario " + write("in-shift.yaml", csv_scenario + in_shift + "\n"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
}

// Simulated pickers in more zones than there are pickers leave zones with
// nobody: a warning naming them; as many zones as pickers, none.
TEST_F(SimulateCli, ZonesWithoutAPickerAreWarnedAbout) {
  const std::string base = " --set shift=10min --set pickers.awareness=zone --set pickers.count=3";
  CliRun r = run("simulate -q --scenario " + small_ + base + " --set pickers.zones=5");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("warning: pickers.zones 5 with pickers.count 3 (awareness: zone): "
                               "zones 3 to 4 have no picker"));
  r = run("simulate -q --scenario " + small_ + base + " --set pickers.zones=4");
  EXPECT_THAT(r.err, HasSubstr("zone 3 has no picker")) << r.err;
  r = run("simulate -q --scenario " + small_ + base + " --set pickers.zones=3");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
}

// More zones than aisles leave zones with no work, whatever the picker
// count: the 4 aisles in 6 zones fill zones 0, 1, 3, 4 (zone (a-1)*6/4).
TEST_F(SimulateCli, ZonesWithoutAnAisleAreWarnedAbout) {
  const std::string base = " --set shift=10min --set pickers.awareness=zone --set pickers.count=6";
  CliRun r = run("simulate -q --scenario " + small_ + base + " --set pickers.zones=6");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err,
            "warning: pickers.zones 6 with layout.generate.aisles 4 (awareness: zone): zones 2, 5 "
            "hold no aisle, so the pickers working them (picker p works zone p mod 6) never pick; "
            "expected pickers.zones <= 4\n");
  r = run("simulate -q --scenario " + small_ + base + " --set pickers.zones=4");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
}

// With traffic, an aisle width near a lane edge flips one robot at a time
// into robots passing: a warning naming both widths; away from it, none.
TEST_F(SimulateCli, AnAisleWidthOnALaneEdgeIsWarnedAbout) {
  const std::string base = " --set shift=10min --set traffic.model=zones";
  CliRun r =
      run("simulate -q --scenario " + small_ + base + " --set layout.generate.aisle_width=2.9");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("warning: traffic: layout.generate.aisle_width 2.9 m is 0.1 m short "
                               "of 2 lanes of traffic.lane_width 1.5 m; it holds 1 lane: one "
                               "robot at a time"));
  EXPECT_THAT(r.err, HasSubstr("(3 m would hold 2 lanes: robots pass a dwelling one)"));
  r = run("simulate -q --scenario " + small_ + base + " --set layout.generate.aisle_width=3");
  EXPECT_THAT(r.err, HasSubstr("aisle_width 3 m holds 2 lanes of traffic.lane_width 1.5 m with 0 m "
                               "to spare (2 lanes: robots pass a dwelling one); below 3 m it would "
                               "hold 1 lane"))
      << r.err;
  for (const std::string width : {"2.5", "3.6"}) {
    r = run("simulate -q --scenario " + small_ + base +
            " --set layout.generate.aisle_width=" + width);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err, "") << width;
  }
  // Without traffic, aisle width changes no lanes: no warning.
  r = run("simulate -q --scenario " + small_ +
          " --set shift=10min --set layout.generate.aisle_width=2.9");
  EXPECT_EQ(r.err, "");
}

TEST_F(SimulateCli, OutputFilesAreIdenticalAcrossRunsAndThreads) {
  ASSERT_EQ(run("simulate -q --scenario " + small_ + " --out " + path("a")).exit_code, 0);
  ASSERT_EQ(run("simulate -q --threads 1 --scenario " + small_ + " --out " + path("b")).exit_code,
            0);
  for (const char* f : {"summary.json", "visits.csv", "orders.csv", "timeseries.csv"}) {
    const std::string a = slurp(file("a") / f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_EQ(a, slurp(file("b") / f)) << f;
  }
  const auto summary = nlohmann::json::parse(slurp(file("a") / "summary.json"));
  EXPECT_GT(summary["kpis"]["lines"].get<double>(), 0);
}

TEST_F(SimulateCli, CompareListsPoliciesWithIntervals) {
  const CliRun r = run("compare -n 2 --policies ratio --policies density --scenario " + small_ +
                       " --out " + path("cmp"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("baseline"));
  EXPECT_THAT(r.out, HasSubstr("ratio"));
  const auto data = nlohmann::json::parse(slurp(file("cmp") / "compare.json"));
  ASSERT_EQ(data["policies"].size(), 3u);
  EXPECT_EQ(data["policies"][0]["name"], "baseline");
  EXPECT_TRUE(data["policies"][1]["kpis"]["dwell_mean_s"].contains("ci95"));
  // The answer compare is run for, after the table, as in compare.json.
  const std::string text = data["skip_verdict"]["text"].get<std::string>();
  ASSERT_FALSE(text.empty());
  EXPECT_THAT(r.out, HasSubstr("\nDoes skipping pay here? " + text.substr(0, text.find(' '))));
  EXPECT_THAT(r.out, HasSubstr("  - A gain or loss is a paired difference to the baseline"));
  EXPECT_EQ(data["skip_verdict"]["judgements"].size(), 2u);
  const CliRun bad = run("compare --policies fastest --scenario " + small_);
  EXPECT_EQ(bad.exit_code, 2) << bad.err;  // a usage error, as a value CLI11 checks
  EXPECT_THAT(bad.err, HasSubstr("unknown policy 'fastest'"));
  // A policy named twice would run twice, as two rows of one policy.
  const CliRun twice = run("compare --policies ratio --policies ratio --scenario " + small_);
  EXPECT_EQ(twice.exit_code, 2) << twice.err;
  EXPECT_THAT(twice.err, HasSubstr("--policies: 'ratio' is given twice; name each once"));
}

// ---------------------------------------------------- usage and flags --

TEST_F(SimulateCli, AnUnknownCommandIsNamedWithTheCommands) {
  const CliRun r = run("bogus");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("error: unknown command 'bogus'; the commands are: layout, "
                               "simulate, compare, report, verify-run, keys, sweep, size, serve, "
                               "replay, vda5050, agv-sim"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("A subcommand is required")));
}

// `fleetpick` alone shows the commands, each with what it does (exit 2).
TEST_F(SimulateCli, NoCommandShowsTheCommands) {
  const CliRun r = run("");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("Usage: fleetpick [OPTIONS] SUBCOMMAND"));
  for (const char* command : {"simulate", "compare", "serve", "agv-sim", "vda5050"})
    EXPECT_THAT(r.err, HasSubstr(std::string("  ") + command)) << command;
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("A subcommand is required")));
}

// The version comes from CMakeLists.txt's project(VERSION), read here.
TEST_F(SimulateCli, VersionIsTheProjectVersion) {
  const std::string cmake = slurp(FLEETPICK_SOURCE_DIR "/CMakeLists.txt");
  const std::string marker = "project(fleetpick VERSION ";
  const size_t at = cmake.find(marker);
  ASSERT_NE(at, std::string::npos);
  const size_t begin = at + marker.size();
  const std::string version = cmake.substr(begin, cmake.find(' ', begin) - begin);
  const CliRun r = run("--version");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "fleetpick " + version + "\n");
}

TEST_F(SimulateCli, CompareAndSweepTakeQuiet) {
  for (const char* args :
       {"compare -q -n 1 --policies next_in_sequence", "sweep -q -n 1 --grid pickers.count=2"}) {
    SCOPED_TRACE(args);
    const CliRun r = run(std::string(args) + " --scenario " + small_ + " --out " + path("o"));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_TRUE(std::filesystem::exists(path("o/manifest.json")));
    std::filesystem::remove_all(path("o"));
  }
}

// A first row of data is reported as a missing header row, with the columns
// expected; so is a header without the required columns.
TEST_F(SimulateCli, AnOrdersCsvWithoutAHeaderRowSaysWhatTheHeaderIs) {
  const std::string expected =
      "expected a header row: order_id,release_s,sku,quantity[,function,priority,due_s]";
  const std::string scenario_head =
      "shift: 1h\nlayout:\n  generate:\n    aisles: 4\n    bays_per_side: 10\n"
      "orders:\n  source: csv\n  csv: ";
  const std::string headerless = write("headerless.csv", "1,0,SKU000001,1\n1,5,SKU000002,1\n");
  CliRun r = run("simulate -q --scenario " + write("a.yaml", scenario_head + headerless + "\n"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(headerless + ":1: " + expected + "; got '1,0,SKU000001,1'"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("duplicate header column")))
      << "the duplicate '1' is not what is wrong";
  const std::string renamed =
      write("renamed.csv", "order,release_s,sku,quantity\nA,0,SKU000001,1\n");
  r = run("simulate -q --scenario " + write("b.yaml", scenario_head + renamed + "\n"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(renamed + ":1: missing column 'order_id' in header (" + expected));
}

// serve checks its flags before it writes anything (the state folder, the
// tokens it generates, the store); a bad value is a usage error (exit 2).
TEST_F(SimulateCli, ServeFlagsAreCheckedBeforeAnythingIsWritten) {
  struct Case {
    std::string flags, message;
    int exit_code;
  };
  const std::string file = write("a-file", "x");
  for (const Case& c :
       {Case{"--speed 0", "error: --speed 0: expected a factor from 0.01 to 100000", 2},
        Case{"--speed 1e9", "error: --speed 1000000000: expected a factor from 0.01 to 100000", 2},
        Case{"--http-threads 8 --event-streams 8",
             "error: --event-streams 8: expected fewer than --http-threads (8)", 2},
        Case{"--event-streams 64",
             "error: --event-streams 64: expected fewer than --http-threads (64)", 2},
        Case{"--duration soon", "error: --duration: expected a positive duration", 2},
        Case{"--out " + file, "error: --out " + file + ": exists and is not a folder", 1},
        Case{"--robots vda5050 --vda-broker broker:mqtt",
             "error: --vda-broker broker:mqtt: expected HOST:PORT", 2},
        Case{"--robots vda5050 --vda-protocol 3.0.0",
             "error: --vda-protocol 3.0.0: expected 2.0.0 or 2.1.0", 2},
        Case{"--robots vda5050 --vda-state-timeout 0s",
             "error: --vda-state-timeout: expected a positive duration like 5s, got '0s'", 2},
        Case{"--robots vda5050 --vda-credentials " + path("none.json"),
             "error: --vda-credentials: " + path("none.json") + ": cannot open file", 1}}) {
    SCOPED_TRACE(c.flags);
    const CliRun r = run("serve --port 0 --state-dir " + path("state") + " " + c.flags);
    EXPECT_EQ(r.exit_code, c.exit_code);
    EXPECT_THAT(r.err, HasSubstr(c.message));
    EXPECT_FALSE(std::filesystem::exists(path("state"))) << "written before the flag was refused";
  }
}

// A token bound to a picker the site does not have stops serve before it
// listens, naming the entry and the site's pickers, never the token.
TEST_F(SimulateCli, ServeRefusesATokenBoundToAPickerTheSiteDoesNotHave) {
  const std::string tokens =
      write("tokens.yaml",
            "tokens:\n  - {name: ops, role: admin, token: admin-token-0123456789}\n"
            "  - {name: tablet-9, role: picker, token: picker-token-0123456789, picker: P99}\n");
  const CliRun r = run("serve --port 0 --duration 1s --state-dir " + path("state") + " --tokens " +
                       tokens + " --set pickers.count=12");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err,
              HasSubstr(tokens + ": token 2 ('tablet-9'): bound to picker 'P99', which the "
                                 "site does not have; expected one of its pickers (P01 to P12)"));
  EXPECT_THAT(r.err, Not(HasSubstr("picker-token-0123456789")));
  EXPECT_THAT(r.out, Not(HasSubstr("listening on")));
}

}  // namespace
}  // namespace fleetpick
