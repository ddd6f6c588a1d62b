// Golden outputs: three shipped scenarios are simulated and their
// summary.json and visits.csv compared byte for byte with the files under
// tests/sim/golden/<scenario>/. Any drift (a model change, a different libm,
// floating-point contraction, an iteration-order change) fails here with the
// first differing line.
//
// The goldens change only in a deliberate commit that explains why the
// outputs changed: regenerate them with scripts/update-golden (which runs
// this test with FLEETPICK_UPDATE_GOLDEN=1) and commit them on their own.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>

#include "apps/cli_runner.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/sim/simulator.h"

namespace fleetpick::sim {
namespace {

namespace fs = std::filesystem;

const fs::path kSource = FLEETPICK_SOURCE_DIR;
const fs::path kGolden = kSource / "tests/sim/golden";

// default: the full 8 h shift with a rate profile; zoned-pickers: zones,
// Poisson lines, a function mix and return_after_chosen; wms-orders: orders
// from a CSV export.
const char* const kScenarios[] = {"default", "zoned-pickers", "wms-orders"};

bool updating() {
  const char* v = std::getenv("FLEETPICK_UPDATE_GOLDEN");
  return v != nullptr && std::string_view(v) == "1";
}

std::string read_all(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// "" when equal, else the first differing line (1-based) of both texts.
std::string first_difference(const std::string& expected, const std::string& actual) {
  if (expected == actual) return "";
  std::istringstream e(expected), a(actual);
  std::string le, la;
  for (size_t line = 1;; ++line) {
    const bool has_e = static_cast<bool>(std::getline(e, le));
    const bool has_a = static_cast<bool>(std::getline(a, la));
    if (!has_e && !has_a)  // same lines: only the final newline differs
      return "the texts differ only in their final newline";
    if (!has_e || !has_a || le != la) {
      return "first difference at line " + std::to_string(line) +
             "\n  golden: " + (has_e ? le : "<end of file>") +
             "\n  actual: " + (has_a ? la : "<end of file>");
    }
  }
}

struct Outputs {
  std::string summary, visits;
};

Outputs simulate_in_process(const std::string& name) {
  auto scenario = load_scenario_file((kSource / "scenarios" / (name + ".yaml")).string());
  EXPECT_TRUE(scenario.ok()) << scenario.error().message;
  if (!scenario) return {};
  auto site = SiteModel::build(*scenario, 2);
  EXPECT_TRUE(site.ok()) << site.error().message;
  if (!site) return {};
  auto result = simulate(*scenario, **site);
  EXPECT_TRUE(result.ok()) << result.error().message;
  if (!result) return {};
  const Status invariants = check_invariants(*result);
  EXPECT_TRUE(invariants.ok()) << invariants.error().message;
  // Exactly what write_run_files writes.
  return Outputs{summary_json(*scenario, *result, compute_kpis(*result)).dump(2) + "\n",
                 visits_csv(**site, *result)};
}

void expect_matches_golden(const fs::path& golden, const std::string& actual) {
  ASSERT_TRUE(fs::exists(golden)) << golden << " is missing: run scripts/update-golden";
  const std::string diff = first_difference(read_all(golden), actual);
  EXPECT_EQ(diff, "") << golden << " differs from this build's output; if the change is "
                      << "intended, run scripts/update-golden and explain it in the commit";
}

class Golden : public ::testing::TestWithParam<const char*> {};

TEST_P(Golden, InProcessRunMatchesTheGoldenFiles) {
  const std::string name = GetParam();
  const Outputs out = simulate_in_process(name);
  ASSERT_FALSE(out.summary.empty());
  const fs::path dir = kGolden / name;
  if (updating()) {
    fs::create_directories(dir);
    ASSERT_TRUE(write_text_file((dir / "summary.json").string(), out.summary).ok());
    ASSERT_TRUE(write_text_file((dir / "visits.csv").string(), out.visits).ok());
    std::cout << "updated " << dir.string() << "\n";
    return;
  }
  expect_matches_golden(dir / "summary.json", out.summary);
  expect_matches_golden(dir / "visits.csv", out.visits);
}

INSTANTIATE_TEST_SUITE_P(ShippedScenarios, Golden, ::testing::ValuesIn(kScenarios),
                         [](const auto& info) {
                           std::string n = info.param;
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

// The files the user gets: `fleetpick simulate --out` writes the same bytes.
class GoldenCli : public clitest::CliTest, public ::testing::WithParamInterface<const char*> {};

TEST_P(GoldenCli, SimulateCommandWritesTheGoldenFiles) {
  if (updating()) GTEST_SKIP() << "updating the goldens (in-process run)";
  const std::string name = GetParam();
  const std::string scenario = (kSource / "scenarios" / (name + ".yaml")).string();
  const clitest::CliRun r = run("simulate --scenario " + scenario + " --out " + path("out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* file : {"summary.json", "visits.csv"}) {
    SCOPED_TRACE(file);
    expect_matches_golden(kGolden / name / file, read_all(dir_ / "out" / file));
  }
}

INSTANTIATE_TEST_SUITE_P(ShippedScenarios, GoldenCli, ::testing::ValuesIn(kScenarios),
                         [](const auto& info) {
                           std::string n = info.param;
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

TEST(GoldenDiff, NamesTheFirstDifferingLine) {
  EXPECT_EQ(first_difference("a\nb\nc\n", "a\nb\nc\n"), "");
  EXPECT_EQ(first_difference("a\nb\nc\n", "a\nB\nc\n"),
            "first difference at line 2\n  golden: b\n  actual: B");
  EXPECT_EQ(first_difference("a\n", "a\nextra\n"),
            "first difference at line 2\n  golden: <end of file>\n  actual: extra");
  EXPECT_EQ(first_difference("a\n", "a"), "the texts differ only in their final newline");
}

}  // namespace
}  // namespace fleetpick::sim
