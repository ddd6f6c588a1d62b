// Runs the real fleetpick binary (FLEETPICK_BIN): run folders with their
// manifest, verify-run, stale and foreign files, outputs that would replace
// inputs, output paths refused before the run, wall times in milliseconds,
// and the internal-error path.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.h"
#include "process.h"

namespace fleetpick {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

using clitest::CliRun;
using clitest::slurp;

class OutputCli : public clitest::CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    small_ = write(
        "small.yaml",
        "name: out-small\nshift: 1h\nlayout:\n  generate:\n    aisles: 4\n    bays_per_side: 10\n"
        "orders:\n  rate_per_hour: 150\nrobots:\n  count: 6\npickers:\n  count: 2\n");
  }
  CliRun simulate(const std::string& args) const {
    return run("simulate -q --scenario " + small_ + " " + args);
  }
  // Names in a folder that are temporaries of ours.
  std::vector<std::string> temporaries(const std::string& dir) const {
    std::vector<std::string> found;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().filename().string().find(".fleetpick-tmp.") != std::string::npos)
        found.push_back(e.path().filename().string());
    return found;
  }
  std::string small_;
};

TEST_F(OutputCli, RunFolderHasAManifestThatVerifyRunAccepts) {
  ASSERT_EQ(simulate("--out " + path("a")).exit_code, 0);
  ASSERT_EQ(simulate("--threads 1 --out " + path("b")).exit_code, 0);
  const auto manifest = nlohmann::json::parse(slurp(dir_ / "a" / "manifest.json"));
  EXPECT_EQ(manifest["schema"], "fleetpick.manifest/1");
  EXPECT_EQ(manifest["command"], "simulate");
  EXPECT_EQ(manifest["scenario_sha256"].get<std::string>().size(), 64u);
  std::vector<std::string> names;
  for (const auto& f : manifest["files"]) names.push_back(f["name"]);
  EXPECT_EQ(names, (std::vector<std::string>{"summary.json", "visits.csv", "orders.csv",
                                             "timeseries.csv"}));
  EXPECT_EQ(manifest["files"][1]["size"].get<size_t>(), slurp(dir_ / "a" / "visits.csv").size());
  // Nothing in the manifest depends on the clock, the folder or the threads.
  EXPECT_EQ(slurp(dir_ / "a" / "manifest.json"), slurp(dir_ / "b" / "manifest.json"));

  const CliRun v = run("verify-run " + path("a"));
  EXPECT_EQ(v.exit_code, 0) << v.err;
  EXPECT_THAT(v.out, HasSubstr("complete simulate run " + manifest["run_id"].get<std::string>()));

  // Another replication is another run.
  ASSERT_EQ(simulate("--replication 1 --out " + path("c")).exit_code, 0);
  EXPECT_NE(nlohmann::json::parse(slurp(dir_ / "c" / "manifest.json"))["run_id"],
            manifest["run_id"]);
}

TEST_F(OutputCli, VerifyRunNamesATamperedOrMissingFile) {
  ASSERT_EQ(simulate("--out " + path("a")).exit_code, 0);
  std::string visits = slurp(dir_ / "a" / "visits.csv");
  visits[visits.size() / 2] = visits[visits.size() / 2] == '1' ? '2' : '1';
  write("a/visits.csv", visits);
  CliRun v = run("verify-run " + path("a"));
  EXPECT_EQ(v.exit_code, 1);
  EXPECT_THAT(v.err, HasSubstr(path("a/visits.csv") + ": SHA-256 differs from manifest.json"));
  fs::remove(dir_ / "a" / "orders.csv");
  v = run("verify-run " + path("a"));
  EXPECT_EQ(v.exit_code, 1);
  EXPECT_THAT(v.err, HasSubstr(path("a/orders.csv") + ": missing"));
  fs::remove(dir_ / "a" / "manifest.json");
  v = run("verify-run " + path("a"));
  EXPECT_EQ(v.exit_code, 1);
  EXPECT_THAT(v.err, HasSubstr(path("a/manifest.json") + ": missing"));
}

TEST_F(OutputCli, StaleOwnFilesAreRemovedAndForeignFilesKept) {
  ASSERT_EQ(simulate("--set output.event_log=true --out " + path("d")).exit_code, 0);
  ASSERT_TRUE(fs::exists(dir_ / "d" / "events.csv"));
  write("d/notes.txt", "the user's own\n");
  write("d/compare.json", "{}\n");  // ours, from another kind of run
  ASSERT_EQ(simulate("--out " + path("d")).exit_code, 0);
  EXPECT_FALSE(fs::exists(dir_ / "d" / "events.csv"));
  EXPECT_FALSE(fs::exists(dir_ / "d" / "compare.json"));
  EXPECT_EQ(slurp(dir_ / "d" / "notes.txt"), "the user's own\n");
  EXPECT_TRUE(temporaries(path("d")).empty());
  EXPECT_EQ(run("verify-run " + path("d")).exit_code, 0);
}

TEST_F(OutputCli, CompareOutIsARunFolderToo) {
  const CliRun r =
      run("compare -n 2 --policies ratio --scenario " + small_ + " --out " + path("cmp"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto manifest = nlohmann::json::parse(slurp(dir_ / "cmp" / "manifest.json"));
  EXPECT_EQ(manifest["command"], "compare");
  EXPECT_EQ(manifest["parameters"]["replications"], 2);
  ASSERT_EQ(manifest["files"].size(), 1u);
  EXPECT_EQ(manifest["files"][0]["name"], "compare.json");
  EXPECT_EQ(run("verify-run " + path("cmp")).exit_code, 0);
  EXPECT_THAT(r.out, Not(HasSubstr("0.00 s")));
}

TEST_F(OutputCli, FailedCommitLeavesNoTemporaries) {
  fs::create_directories(dir_ / "d" / "visits.csv" / "in-the-way");
  const CliRun r = simulate("--out " + path("d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("visits.csv: cannot replace file"));
  EXPECT_TRUE(temporaries(path("d")).empty());
  EXPECT_FALSE(fs::exists(dir_ / "d" / "manifest.json"));
  EXPECT_EQ(run("verify-run " + path("d")).exit_code, 1);
}

TEST_F(OutputCli, ReportOverTheScenarioIsRefusedUnlessForced) {
  const std::string before = slurp(small_);
  CliRun r = simulate("--report " + small_);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("--report: " + small_ +
                               " is the same file as the scenario (--scenario), " + small_));
  EXPECT_THAT(r.err, HasSubstr("--force"));
  EXPECT_EQ(slurp(small_), before);
  // The same file under another spelling is still the same file.
  r = simulate("--report " + dir_.string() + "/./small.yaml");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(slurp(small_), before);

  r = simulate("--force --report " + small_);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(slurp(small_), HasSubstr("<html"));
}

// The JSON in a report page's report-data element.
nlohmann::json embedded_report_data(const std::string& html) {
  const std::string open = R"(<script type="application/json" id="report-data">)";
  const size_t begin = html.find(open);
  if (begin == std::string::npos) return nullptr;
  const size_t end = html.find("</script>", begin);
  return nlohmann::json::parse(html.substr(begin + open.size(), end - begin - open.size()));
}

// --report-data writes the data the report embeds, which `fleetpick report`
// renders again.
TEST_F(OutputCli, ReportDataIsWhatTheReportEmbedsAndRendersAgain) {
  const CliRun r = simulate("--report " + path("r.html") + " --report-data " + path("d.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json data = nlohmann::json::parse(slurp(dir_ / "d.json"));
  EXPECT_EQ(data["kind"], "simulate");
  EXPECT_EQ(data["scenario"]["name"], "out-small");
  EXPECT_EQ(embedded_report_data(slurp(dir_ / "r.html")), data);
  const CliRun again = run("report --data " + path("d.json") + " --out " + path("again.html"));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(embedded_report_data(slurp(dir_ / "again.html")), data);
  // Alone, it writes no page.
  ASSERT_EQ(simulate("--report-data " + path("alone.json")).exit_code, 0);
  EXPECT_EQ(nlohmann::json::parse(slurp(dir_ / "alone.json")), data);
}

// --data may name a compare or sweep run folder; a simulate one holds no
// report data, and the error says how to get it.
TEST_F(OutputCli, ReportDataMayBeARunFolder) {
  ASSERT_EQ(run("sweep -n 1 --grid pickers.count=2,3 --scenario " + small_ + " --out " + path("sw"))
                .exit_code,
            0);
  CliRun r = run("report --data " + path("sw") + " --out " + path("sw.html"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(embedded_report_data(slurp(dir_ / "sw.html")),
            nlohmann::json::parse(slurp(dir_ / "sw" / "sweep.json")));
  // Over its own data, refused as with the file named.
  r = run("report --data " + path("sw") + " --out " + path("sw/sweep.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("is the same file as the report data (--data)"));

  ASSERT_EQ(simulate("--out " + path("run")).exit_code, 0);
  r = run("report --data " + path("run") + " --out " + path("run.html"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("--data " + path("run") +
                               ": a simulate run folder, which holds no report data; write it "
                               "with simulate --report-data FILE"));
  EXPECT_FALSE(fs::exists(dir_ / "run.html"));
  fs::create_directories(dir_ / "empty");
  r = run("report --data " + path("empty") + " --out " + path("e.html"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("a folder without compare.json or sweep.json"));
}

TEST_F(OutputCli, OutFolderHoldingTheOrdersCsvIsRefused) {
  const std::string orders = write("d/orders.csv", "order_id,release_s,sku,quantity\n");
  const std::string scenario =
      write("csv.yaml", "shift: 1h\norders:\n  source: csv\n  csv: d/orders.csv\n");
  const CliRun r = run("simulate -q --scenario " + scenario + " --out " + path("d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(
      r.err,
      HasSubstr(orders + " is the same file as the orders CSV named by the scenario (orders.csv)"));
  EXPECT_EQ(slurp(orders), "order_id,release_s,sku,quantity\n");
}

TEST_F(OutputCli, ReportAndLayoutOutputsOverInputsAreRefused) {
  ASSERT_EQ(simulate("--out " + path("run")).exit_code, 0);
  const std::string data = path("run/summary.json");
  const std::string before = slurp(data);
  CliRun r = run("report --data " + data + " --out " + data);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(data + " is the same file as the report data (--data)"));
  EXPECT_EQ(slurp(data), before);

  ASSERT_EQ(run("layout generate --aisles 2 --bays-per-side 4 --out " + path("lay")).exit_code, 0);
  const std::string bins = slurp(dir_ / "lay" / "bins.csv");
  r = run("layout export " + path("lay") + " --out " + path("lay"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("is the same file as the "));
  EXPECT_THAT(r.err, HasSubstr("table of the layout"));
  EXPECT_FALSE(fs::exists(dir_ / "lay" / "stations.csv"));  // nothing was written
  r = run("layout render " + path("lay") + " --out " + path("lay/layout.yaml"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(path("lay/layout.yaml") + " is the same file as the layout"));
  r = run("layout export " + path("lay") + " --force --out " + path("lay"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(slurp(dir_ / "lay" / "bins.csv"), bins);  // the same tables, rewritten
}

TEST_F(OutputCli, OutputPathsAreCheckedBeforeTheRun) {
  const std::string file = write("a-file", "x");
  // Each is refused with nothing simulated: no summary table on stdout and
  // no folder made for --out.
  for (const std::string& args :
       {"--out " + file, "--out " + file + "/sub",
        "--out " + path("fresh") + " --report " + path("nodir/r.html"),
        "--out " + path("fresh") + " --report " + path("fresh/summary.json"),
        "--out " + path("fresh") + " --report-data " + path("fresh/visits.csv"),
        "--report " + path("r.out") + " --report-data " + path("r.out"),
        "--report-data " + path("nodir/d.json"), "--report " + path(".")}) {
    SCOPED_TRACE(args);
    const CliRun r = run("simulate --scenario " + small_ + " " + args);
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_THAT(r.err, HasSubstr("error: --"));
    EXPECT_THAT(r.out, Not(HasSubstr("Units per hour")));
    EXPECT_FALSE(fs::exists(dir_ / "fresh"));
  }
  CliRun r = run("simulate --scenario " + small_ + " --out " + file);
  EXPECT_THAT(r.err, HasSubstr("--out " + file + ": exists and is not a folder"));
  r = run("simulate --scenario " + small_ + " --report " + path("nodir/r.html"));
  EXPECT_THAT(r.err, HasSubstr("folder " + path("nodir") + " does not exist"));
  r = run("compare -n 1 --scenario " + small_ + " --out " + file);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, Not(HasSubstr("baseline")));
  r = run("report --data " + file + " --out " + path("nodir/r.html"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("does not exist"));
  r = run("layout generate --out " + file);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("exists and is not a folder"));
}

// README's example: --out creates its folder, so a report in it (or in a
// missing folder --out creates on the way) is accepted; any other missing
// folder is still refused before the run.
TEST_F(OutputCli, AReportInTheFolderThatOutCreatesIsAccepted) {
  const std::string work = path("work");
  fs::create_directories(work);
  CliRun r =
      run_in(work, "simulate -q --scenario " + small_ + " --out out/ --report out/report.html");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(fs::path(work) / "out" / "report.html"));
  EXPECT_EQ(run("verify-run " + work + "/out").exit_code, 0);
  // A folder above --out that --out creates too.
  r = simulate("--out " + path("a/b/run") + " --report " + path("a/report.html"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "a" / "report.html"));
  // compare and sweep check their outputs the same way.
  r = run("compare -n 1 --policies next_in_sequence --scenario " + small_ + " --out " +
          path("cmp") + " --report " + path("cmp/compare.html"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "cmp" / "compare.html"));
  r = run("sweep -n 1 --grid pickers.count=2 --scenario " + small_ + " --out " + path("sw") +
          " --report " + path("sw/sweep.html"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "sw" / "sweep.html"));
  // Still refused: a folder beside --out (not made by it), and one below it.
  for (const std::string& report : {path("elsewhere/r.html"), path("fresh/sub/r.html")}) {
    SCOPED_TRACE(report);
    r = simulate("--out " + path("fresh") + " --report " + report);
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_THAT(r.err, HasSubstr("does not exist"));
    EXPECT_FALSE(fs::exists(dir_ / "fresh"));
  }
}

TEST_F(OutputCli, WallTimesAreInMillisecondsAndShortRunsLogNoProgress) {
  const CliRun r = run("simulate --scenario " + small_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // gtest's POSIX regex, not std::regex (whose GCC 12 code trips
  // -Wmaybe-uninitialized under the sanitizers).
  EXPECT_THAT(r.out, ::testing::ContainsRegex("site built in [0-9 ]+(\\.[0-9]+)? ms, simulated [0-9 ]+ "
                                              "events in [0-9 ]+(\\.[0-9]+)? ms"));
  EXPECT_THAT(r.out, Not(HasSubstr("0.00 s")));
  // stderr is a file here: progress would be a log line, and a short run has none.
  EXPECT_EQ(r.err, "");
}

// RLIMIT_AS cannot be combined with AddressSanitizer's shadow memory.
#if !defined(__SANITIZE_ADDRESS__)
TEST_F(OutputCli, UnexpectedFailureIsAnInternalErrorNotAnAbort) {
  // A site whose distances (about 200 MB for 99 x 100 bays,
  // routing/site_distances.h) do not fit in a 96 MB address space: the
  // allocation throws std::bad_alloc, which nothing in the program expects.
  const std::string big = write(
      "big.yaml", "shift: 10min\nlayout:\n  generate:\n    aisles: 99\n    bays_per_side: 100\n");
  const pid_t pid =
      clitest::spawn({FLEETPICK_BIN, "simulate", "-q", "--scenario", big, "--out", path("d")},
                     path("stdout.txt"), path("stderr.txt"), rlim_t{96} << 20);
  ASSERT_GT(pid, 0);
  const int status = clitest::wait_for(pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 2);
  const std::string err = slurp(dir_ / "stderr.txt");
  EXPECT_THAT(err, HasSubstr("fleetpick: internal error, please report: std::bad_alloc"));
  EXPECT_THAT(
      err, HasSubstr("command: " + std::string(FLEETPICK_BIN) + " simulate -q --scenario " + big));
  EXPECT_THAT(err, HasSubstr("input: --scenario " + big));
  EXPECT_FALSE(fs::exists(dir_ / "d"));
}
#endif

TEST_F(OutputCli, VerifyRunSaysWhetherTheFolderIsMissingOrAFile) {
  CliRun r = run("verify-run " + path("nonexistent"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("error: " + path("nonexistent") + ": does not exist"));
  const std::string file = write("a-file", "x");
  r = run("verify-run " + file);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("error: " + file + ": not a folder"));
}

}  // namespace
}  // namespace fleetpick
