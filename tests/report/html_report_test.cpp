#include "fleetpick/report/html_report.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fleetpick {
namespace {

using nlohmann::json;

const std::string kFixtures = std::string(FLEETPICK_SOURCE_DIR) + "/tests/report/fixtures/";

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

json fixture(const std::string& name) { return json::parse(read_file(kFixtures + name)); }

// The text between <script type="application/json" id="report-data"> and the
// first "</script" after it: what the HTML parser would give JSON.parse.
std::string embedded_data(const std::string& page) {
  const std::string open = R"(<script type="application/json" id="report-data">)";
  const size_t start = page.find(open);
  if (start == std::string::npos) return {};
  const size_t body = start + open.size();
  const size_t end = page.find("</script", body);
  return page.substr(body, end - body);
}

// A scratch file in the test's temp dir, removed at scope exit.
class TempFile {
 public:
  explicit TempFile(const std::string& name, const std::string& content = "")
      : path_(std::filesystem::temp_directory_path() /
              (std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "-" + name)) {
    if (!content.empty()) std::ofstream(path_, std::ios::binary) << content;
  }
  ~TempFile() { std::filesystem::remove(path_); }
  std::string path() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

TEST(HtmlReport, EmbedsTheDataSoThatItParsesBack) {
  const json data = fixture("simulate.json");
  const std::string page = render_html_report(data);
  const std::string embedded = embedded_data(page);
  ASSERT_FALSE(embedded.empty());
  EXPECT_EQ(json::parse(embedded), data);
}

TEST(HtmlReport, ScriptEndTagInAStringDoesNotBreakOut) {
  json data = fixture("simulate.json");
  const std::string evil = "</script><script>alert(1)</script><!-- </SCRIPT >";
  data["title"] = evil;
  data["scenario"]["name"] = evil;
  const std::string page = render_html_report(data);
  const std::string embedded = embedded_data(page);
  // The element ends exactly where the template ends it: everything up to the
  // first "</script" is the whole document, which parses back unchanged.
  EXPECT_EQ(json::parse(embedded), data);
  EXPECT_EQ(embedded.find('<'), std::string::npos);
  EXPECT_EQ(page.find("<script>alert(1)"), std::string::npos);
}

TEST(HtmlReport, TitleIsHtmlEscaped) {
  json data = fixture("compare.json");
  data["title"] = "A & B <i>\"x\"</i>";
  const std::string page = render_html_report(data);
  EXPECT_NE(page.find("<title>A &amp; B &lt;i&gt;&quot;x&quot;&lt;/i&gt;</title>"),
            std::string::npos);
}

TEST(HtmlReport, MarkersAreReplacedEvenWhenTheDataHoldsThem) {
  json data = fixture("simulate.json");
  data["title"] = "@@FLEETPICK_REPORT_DATA@@";
  data["scenario"]["name"] = "@@FLEETPICK_TITLE@@";
  const std::string page = render_html_report(data);
  EXPECT_EQ(json::parse(embedded_data(page)), data);
  EXPECT_NE(page.find("<title>@@FLEETPICK_REPORT_DATA@@</title>"), std::string::npos);
}

TEST(HtmlReport, InvalidUtf8IsReplacedNotFatal) {
  json data = fixture("simulate.json");
  data["title"] = std::string("bad \xff byte");
  const std::string page = render_html_report(data);
  EXPECT_EQ(json::parse(embedded_data(page))["title"], "bad \xEF\xBF\xBD byte");
}

TEST(HtmlReport, OrderedJsonKeepsKeyOrder) {
  nlohmann::ordered_json data;
  data["schema"] = kReportSchema;
  data["kind"] = "compare";
  data["a_last_alphabetically_first"] = 1;
  EXPECT_EQ(script_safe_json(data),
            R"({"schema":"fleetpick.report/1","kind":"compare","a_last_alphabetically_first":1})");
}

TEST(HtmlReport, PageHoldsTheBundleOrTheFallback) {
  const std::string page = render_html_report(fixture("simulate.json"));
  EXPECT_EQ(page.find("@@FLEETPICK_"), std::string::npos);
  EXPECT_NE(page.find("<script type=\"application/json\" id=\"report-data\">"), std::string::npos);
  if (html_report_has_bundle()) {
    // The built page: ECharts inlined, no external resources.
    EXPECT_GT(page.size(), 200'000u);
    EXPECT_NE(page.find("__reportReady"), std::string::npos);
    EXPECT_NE(page.find("echarts"), std::string::npos);
    EXPECT_EQ(page.find("<script src="), std::string::npos);
    EXPECT_EQ(page.find("<link "), std::string::npos);
  } else {
    EXPECT_NE(page.find("FLEETPICK_BUILD_WEB=OFF"), std::string::npos);
  }
}

TEST(HtmlReport, WriteCreatesTheFile) {
  TempFile out("report.html");
  const json data = fixture("compare.json");
  ASSERT_TRUE(write_html_report(data, out.path()).ok());
  EXPECT_EQ(read_file(out.path()), render_html_report(data));
}

TEST(HtmlReport, WriteToAMissingDirectoryNamesThePath) {
  const Status s = write_html_report(fixture("compare.json"), "/nonexistent-dir/x/report.html");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("/nonexistent-dir/x/report.html: cannot write"),
            std::string::npos);
}

// ---- Validation and loading.

TEST(ReportData, FixturesValidate) {
  for (const char* name : {"simulate.json", "compare.json", "sweep.json"}) {
    const Status s = validate_report_data(fixture(name), name);
    EXPECT_TRUE(s.ok()) << s.error().message;
  }
}

struct BrokenCase {
  std::string name;
  std::string fixture;
  json::json_pointer pointer;
  json value;  // null: erase the key
  std::string expected;
};

class ReportDataBroken : public ::testing::TestWithParam<BrokenCase> {};

TEST_P(ReportDataBroken, NamesTheKeyAndWhatWasExpected) {
  const BrokenCase& c = GetParam();
  json data = fixture(c.fixture);
  if (c.value.is_null()) {
    data.at(c.pointer.parent_pointer()).erase(c.pointer.back());
  } else {
    data[c.pointer] = c.value;
  }
  const Status s = validate_report_data(data, "r.json");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, c.expected);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ReportDataBroken,
    ::testing::Values(
        BrokenCase{
            "WrongSchema", "simulate.json", json::json_pointer("/schema"), "fleetpick.report/2",
            R"(r.json: key 'schema': expected "fleetpick.report/1", got "fleetpick.report/2")"},
        BrokenCase{"MissingSchema", "simulate.json", json::json_pointer("/schema"), nullptr,
                   "r.json: key 'schema': missing"},
        BrokenCase{
            "UnknownKind", "simulate.json", json::json_pointer("/kind"), "summary",
            R"(r.json: key 'kind': expected "simulate", "compare" or "sweep", got "summary")"},
        BrokenCase{"FiducialXNotANumber", "simulate.json",
                   json::json_pointer("/layout/fiducials/3/x"), "1.5",
                   "r.json: key 'layout.fiducials[3].x': expected a number, got a string"},
        BrokenCase{"DuplicateFiducial", "simulate.json",
                   json::json_pointer("/layout/fiducials/1/id"), 1,
                   "r.json: key 'layout.fiducials[1].id': fiducial id 1 appears twice"},
        BrokenCase{"MissingLayout", "simulate.json", json::json_pointer("/layout"), nullptr,
                   "r.json: key 'layout': missing"},
        BrokenCase{
            "ShelfNotARect", "simulate.json", json::json_pointer("/layout/shelves/0"),
            json::array({1, 2}),
            "r.json: key 'layout.shelves[0]': expected [min_x, min_y, max_x, max_y], got an array"},
        BrokenCase{
            "BadStationKind", "simulate.json", json::json_pointer("/layout/stations/0/kind"),
            "dock",
            R"(r.json: key 'layout.stations[0].kind': expected "induction", "packing" or "charging", got "dock")"},
        BrokenCase{"HistogramEdges", "simulate.json", json::json_pointer("/dwell/histogram/counts"),
                   json::array({1, 2}),
                   "r.json: key 'dwell.histogram': expected one more bin edge than counts, got 19 "
                   "edges and 2 counts"},
        BrokenCase{"SeriesLength", "simulate.json", json::json_pointer("/time_series/units"),
                   json::array({1, 2, 3}),
                   "r.json: key 'time_series.units': expected 32 values (as t_s), got 3"},
        BrokenCase{"KpiNotANumber", "simulate.json", json::json_pointer("/kpis/skips"), "many",
                   "r.json: key 'kpis.skips': expected a number, got a string"},
        BrokenCase{"BadCdfPoint", "simulate.json", json::json_pointer("/dwell/cdf/2"),
                   json::array({1}),
                   "r.json: key 'dwell.cdf[2]': expected a pair [number, number], got an array"},
        BrokenCase{"UnknownBaseline", "compare.json", json::json_pointer("/baseline"), "none",
                   R"(r.json: key 'baseline': "none" is not the name of a policy)"},
        BrokenCase{"UnknownSkipAnswer", "compare.json", json::json_pointer("/skip_verdict"),
                   json{{"answer", "maybe"}, {"text", "?"}},
                   "r.json: key 'skip_verdict.answer': expected pays, trade_off, costs, "
                   R"(no_clear_difference or cannot_tell, got "maybe")"},
        BrokenCase{"SkipNotesNotAList", "compare.json", json::json_pointer("/skip_verdict"),
                   json{{"answer", "pays"}, {"text", "?"}, {"notes", "one note"}},
                   "r.json: key 'skip_verdict.notes': expected an array, got a string"},
        BrokenCase{"MissingSkipText", "compare.json", json::json_pointer("/skip_verdict"),
                   json{{"answer", "pays"}}, "r.json: key 'skip_verdict.text': missing"},
        BrokenCase{"MissingMean", "compare.json", json::json_pointer("/policies/1/kpis/skips/mean"),
                   nullptr, "r.json: key 'policies[1].kpis.skips.mean': missing"},
        BrokenCase{"NoPolicies", "compare.json", json::json_pointer("/policies"), json::array(),
                   "r.json: key 'policies': expected at least one policy"},
        BrokenCase{"SweepBadDirection", "sweep.json", json::json_pointer("/objective/direction"),
                   "up", R"(r.json: key 'objective.direction': expected "max" or "min", got "up")"},
        BrokenCase{"SweepNoAxes", "sweep.json", json::json_pointer("/axes"), json::array(),
                   "r.json: key 'axes': expected at least one swept key"},
        BrokenCase{"SweepPointMissesAKey", "sweep.json",
                   json::json_pointer("/points/3/values/pickers.count"), nullptr,
                   "r.json: key 'points[3].values.pickers.count': missing"},
        BrokenCase{"SweepBestOutOfRange", "sweep.json", json::json_pointer("/best/runner_up"), 12,
                   "r.json: key 'best.runner_up': expected a point index below 12, got 12"}),
    [](const ::testing::TestParamInfo<BrokenCase>& info) { return info.param.name; });

TEST(ReportData, TopLevelMustBeAnObject) {
  const Status s = validate_report_data(json::array({1}), "r.json");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "r.json: expected a JSON object at the top level, got an array");
}

TEST(ReportData, ReportsSeveralProblemsOneALine) {
  json data = fixture("simulate.json");
  data["layout"]["fiducials"][0]["x"] = "a";
  data["layout"]["fiducials"][1]["y"] = "b";
  const Status s = validate_report_data(data, "r.json");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message,
            "r.json: key 'layout.fiducials[0].x': expected a number, got a string\n"
            "r.json: key 'layout.fiducials[1].y': expected a number, got a string");
}

TEST(ReportData, NullMeansMissingForOptionalKeys) {
  json data = fixture("simulate.json");
  data["dwell"] = nullptr;
  data["time_series"] = nullptr;
  const Status s = validate_report_data(data, "r.json");
  EXPECT_TRUE(s.ok()) << s.error().message;
}

TEST(ReportData, LoadMissingFileNamesIt) {
  auto r = load_report_data("/nonexistent/report.json");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "/nonexistent/report.json: cannot open: No such file or directory");
}

TEST(ReportData, LoadBadJsonNamesLineAndColumn) {
  TempFile f("bad.json", "{\n  \"schema\": \"fleetpick.report/1\",\n  \"kind\": ,\n}\n");
  auto r = load_report_data(f.path());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message.rfind(f.path() + ":3:11: invalid JSON: syntax error", 0), 0u)
      << r.error().message;
}

TEST(ReportData, LoadTruncatedJson) {
  TempFile f("truncated.json", "{\"schema\": \"fleetpick.report/1\"");
  auto r = load_report_data(f.path());
  ASSERT_FALSE(r.ok());
  // Column of the last character read: the input ends there.
  EXPECT_NE(r.error().message.find(
                f.path() +
                ":1:32: invalid JSON: syntax error while parsing object - unexpected end of input"),
            std::string::npos)
      << r.error().message;
}

TEST(ReportData, LoadValidatesTheSchema) {
  TempFile f("old.json", R"({"schema": "fleetpick.report/0", "kind": "simulate"})");
  auto r = load_report_data(f.path());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(
      r.error().message,
      f.path() + R"(: key 'schema': expected "fleetpick.report/1", got "fleetpick.report/0")");
}

TEST(ReportData, LoadsAFixture) {
  auto r = load_report_data(kFixtures + "compare.json");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)["kind"], "compare");
}

}  // namespace
}  // namespace fleetpick
