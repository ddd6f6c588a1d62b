// Regression tests for the scenario and layout hardening findings, on the
// real binary: every bad input exits 1 with a message naming the key or the
// file and line; none crashes (134, 136, 139), hangs, or exits 0 with a
// wrong result.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "cli_runner.h"

namespace fleetpick {
namespace {

using ::testing::HasSubstr;

class ScenarioCli : public clitest::CliTest {};

struct Finding {
  const char* set;       // a --set override
  const char* expected;  // part of the message
};

// The findings of the hardening review, each as the user typed it.
const Finding kFindings[] = {
    {"pickers.zones=4294967296",
     "--set pickers.zones=4294967296: pickers.zones: expected an integer in 1..1000"},
    {"pickers.zones=2147483647", "pickers.zones: expected an integer in 1..1000, got '2147483647'"},
    {"induction.lanes=4294967296",
     "induction.lanes: expected an integer in 1..1000, got '4294967296'"},
    {"layout.generate.aisles=4294967297", "layout.generate.aisles: expected an integer in 1..99"},
    {"policy.max_skips_per_item=4294967296",
     "policy.max_skips_per_item: expected an integer in 0..1000"},
    {"layout.generate.station_zone_depth=1e12",
     "layout.generate.station_zone_depth: expected a distance in 2..1000 m"},
    {"orders.rate_per_hour=1e12",
     "orders.rate_per_hour: expected a number in 0..1000000 orders/h, got '1e12'"},
    {"shift=87600h", "shift: expected a duration in 1s..168h"},
    {"robots.speed=1e-300", "robots.speed: expected a speed in 0.05..5 m/s, got '1e-300'"},
    {"orders.lines_per_order={dist: geometric, mean: 1e300}",
     "orders.lines_per_order.mean: expected a mean in 1..1000"},
    {"orders.units_per_line={dist: uniform, lo: 1, hi: 9223372036854775807}",
     "orders.units_per_line.hi: expected an integer in 1..100000, got"},
    {"policy.radius=0", "policy.radius: expected a distance in 0.1..1000 m, got '0'"},
};

TEST_F(ScenarioCli, EveryOverrideFindingExitsOneNamingTheKey) {
  for (const Finding& f : kFindings) {
    const auto r = run("simulate --quiet --set '" + std::string(f.set) + "'");
    EXPECT_EQ(r.exit_code, 1) << f.set << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(f.expected)) << f.set;
    EXPECT_TRUE(r.out.empty()) << f.set << ": ran anyway:\n" << r.out;
  }
}

TEST_F(ScenarioCli, TheSameFindingsInAFileNameFileLineAndColumn) {
  const std::string file =
      write("s.yaml", "name: hardening\npickers:\n  count: 4\n  zones: 4294967296\n");
  auto r = run("simulate --quiet --scenario " + file);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(
      r.err,
      HasSubstr(file + ":4:10: pickers.zones: expected an integer in 1..1000, got '4294967296'"));
  const std::string rate = write("rate.yaml", "orders:\n  rate_per_hour: 1e12\n");
  r = run("simulate --quiet --scenario " + rate);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err,
              HasSubstr(rate + ":2:18: orders.rate_per_hour: expected a number in 0..1000000"));
}

TEST_F(ScenarioCli, DuplicateKeysAreRefused) {
  const std::string file = write("dup.yaml", "policy:\n  max_dwell: 60s\n  max_dwell: 120s\n");
  const auto r = run("simulate --quiet --scenario " + file);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(file + ":3:3: policy.max_dwell: duplicate key"));
}

TEST_F(ScenarioCli, AFolderOrAnEmptyFileIsAnError) {
  auto r = run("simulate --quiet --scenario " + path(""));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("is a folder, expected a scenario YAML file"));
  const std::string empty = write("empty.yaml", "");
  r = run("simulate --quiet --scenario " + empty);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(empty + ": the file is empty"));
}

TEST_F(ScenarioCli, OverridesAreJudgedTogether) {
  // layout.source=folder alone lacks a path; with the second --set the pair
  // is complete, and the error (if any) is about the folder, not the --set.
  const auto r =
      run("simulate --quiet --set layout.source=folder --set layout.path=" + path("missing-site"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("missing-site"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("required when layout.source")));
}

// A layout folder from the generator, with its bounds replaced.
std::string huge_layout(const clitest::CliTest& t, const std::string& dir,
                        const std::string& bounds) {
  (void)t;
  return "sed -i 's/^bounds: .*/bounds: " + bounds + "/' " + dir + "/layout.yaml";
}

TEST_F(ScenarioCli, HugeLayoutBoundsAreRefusedBeforeAllocating) {
  const std::string site = path("site");
  ASSERT_EQ(run("layout generate --aisles 2 --bays-per-side 3 --out " + site).exit_code, 0);
  ASSERT_EQ(std::system(huge_layout(*this, site, "[0, 0, 1e6, 1e6]").c_str()), 0);
  auto r = run("layout validate " + site);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("the site is 1e+06 m x 1e+06 m; at a routing resolution of 0.5 m "
                               "that is 4e+12 grid cells"));
  r = run("simulate --quiet --set layout.source=folder --set layout.path=" + site);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("(layout.routing_resolution): the site is 1e+06 m x 1e+06 m"));
}

TEST_F(ScenarioCli, DuplicateKeysInALayoutAreRefused) {
  const std::string site = path("site");
  ASSERT_EQ(run("layout generate --aisles 2 --bays-per-side 3 --out " + site).exit_code, 0);
  ASSERT_EQ(
      std::system(
          ("sed -i 's/^walls: \\[\\]/walls: []\\nname: again/' " + site + "/layout.yaml").c_str()),
      0);
  const auto r = run("layout validate " + site);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("layout.yaml:9:1: name: duplicate key"));
}

TEST_F(ScenarioCli, KeysListsTheSchema) {
  const auto r = run("keys");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.out, HasSubstr("pickers.zones"));
  EXPECT_THAT(r.out, HasSubstr("1..1000"));
  const auto md = run("keys --markdown");
  EXPECT_THAT(md.out, HasSubstr("| `robots.speed` | speed | `1` | m/s | 0.05..5 m/s |"));
}

}  // namespace
}  // namespace fleetpick
