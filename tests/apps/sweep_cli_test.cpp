// `fleetpick sweep` and `fleetpick size` through the real binary: bad
// --grid values are refused before any run (exit 1, as a bad --set; the
// option named), a bad --target/--cost/--objective too (exit 2: a usage
// error, as a flag's value CLI11 checks), a small sweep writes a verified run folder with a tidy
// CSV, and size reports a mix, or "no mix meets the targets" with exit 1.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_runner.h"

namespace fleetpick::clitest {
namespace {

const std::string kSmall = std::string(FLEETPICK_SOURCE_DIR) + "/scenarios/small-site.yaml";
const std::string kShort = " --scenario " + kSmall + " --set shift=30min ";

using SweepCli = CliTest;

TEST_F(SweepCli, BadGridIsRefusedNamingIt) {
  struct Case {
    std::string grid, expect;
  };
  for (const Case& c : {Case{"pickers.count", "--grid pickers.count: expected key=v1,v2"},
                        Case{"pickers.cont=1,2", "unknown scenario key 'pickers.cont'"},
                        Case{"pickers.count=2,many", "--grid pickers.count: value 'many'"},
                        Case{"policy.max_dwell=10s,-3s", "--grid policy.max_dwell: value '-3s'"}}) {
    const auto r = run("sweep" + kShort + "-n 1 --grid " + c.grid + " --out " + path("o"));
    EXPECT_EQ(r.exit_code, 1) << c.grid << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(path("o")))
        << "nothing may be written before the grid is checked";
  }
  const auto missing = run("sweep" + kShort + "-n 1");
  EXPECT_EQ(missing.exit_code, 2) << missing.err;  // --grid is required: a usage error
  const auto objective = run("sweep" + kShort + "-n 1 --grid pickers.count=2 --objective speed");
  EXPECT_EQ(objective.exit_code, 2) << objective.err;
  EXPECT_NE(objective.err.find("--objective speed: unknown KPI 'speed'"), std::string::npos)
      << objective.err;
}

TEST_F(SweepCli, WritesVerifiedFolderTidyCsvAndReport) {
  const auto r = run("sweep" + kShort +
                     "-n 2 --threads 2 --grid pickers.count=2,4 --grid policy.max_dwell=30s,90s" +
                     " --out " + path("o") + " --report " + path("r.html"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("best: "), std::string::npos) << r.out;
  const std::string csv = slurp(path("o/sweep.csv"));
  std::istringstream lines(csv);
  std::string header;
  std::getline(lines, header);
  EXPECT_EQ(header.rfind("pickers.count,policy.max_dwell,replication,units_per_hour,", 0), 0u)
      << header;
  size_t rows = 0;
  for (std::string line; std::getline(lines, line);) ++rows;
  EXPECT_EQ(rows, 4u * 2u);
  EXPECT_NE(csv.find("\n2,30,0,"), std::string::npos) << "durations are written in seconds";
  const auto doc = nlohmann::json::parse(slurp(path("o/sweep.json")));
  EXPECT_EQ(doc["kind"], "sweep");
  EXPECT_EQ(doc["points"].size(), 4u);
  const auto verify = run("verify-run " + path("o"));
  EXPECT_EQ(verify.exit_code, 0) << verify.err;
  EXPECT_NE(slurp(path("r.html")).find("\"kind\":\"sweep\""), std::string::npos);
  // The report command renders the saved sweep.json again.
  const auto again = run("report --data " + path("o/sweep.json") + " --out " + path("r2.html"));
  EXPECT_EQ(again.exit_code, 0) << again.err;
}

TEST_F(SweepCli, BadTargetsAndCostsAreRefused) {
  struct Case {
    std::string args, expect;
  };
  for (const Case& c :
       {Case{"--target 'speed>=3'",
             "--target speed>=3: unknown KPI 'speed' (expected one of units_per_hour"},
        Case{"--target 'units_per_hour=3'", "expected KPI>=value or KPI<=value"},
        Case{"--target 'order_cycle_p95_s<=soon'", "is a time: expected a duration"},
        Case{"--target 'units_per_hour>=10' --cost truck_hour=3",
             "--cost truck_hour=3: expected robot_hour"},
        Case{"--target 'units_per_hour>=10' --cost robot_hour=-2", "expected a cost per hour >= 0"},
        Case{"--target 'units_per_hour>=10' --robots 9..3", "--robots 9..3: expected lo..hi"}}) {
    const auto r = run("size" + kShort + "-n 2 " + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.err;  // usage errors
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
  }
}

TEST_F(SweepCli, SizeFindsAMixOrSaysNone) {
  const auto ok = run("size" + kShort +
                      "-n 2 --target 'units_per_hour>=50' --cost robot_hour=10 --cost picker_hour=30 "
                      "--robots 1..12 --pickers 1..4");
  ASSERT_EQ(ok.exit_code, 0) << ok.err << ok.out;
  EXPECT_NE(ok.out.find("step   1"), std::string::npos) << ok.out;
  EXPECT_NE(ok.out.find("cheapest mix: robots "), std::string::npos) << ok.out;
  EXPECT_NE(ok.out.find("confirming run (fresh replications 2..3)"), std::string::npos) << ok.out;
  const auto none =
      run("size" + kShort + "-n 2 --target 'units_per_hour>=1000000' --robots 1..8 --pickers 1..4");
  EXPECT_EQ(none.exit_code, 1) << none.out;
  EXPECT_NE(none.err.find("no mix meets the targets"), std::string::npos) << none.err;
}

}  // namespace
}  // namespace fleetpick::clitest
