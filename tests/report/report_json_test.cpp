// Reading report data JSON (`fleetpick report --data`) from hostile input:
// numbers outside double's range, deep nesting, duplicate keys, and every
// key of the real documents given a wrong type. Each is an error naming the
// file (and line, column and key where it has one), never an exception or
// a crash.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "fleetpick/report/html_report.h"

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

class ReportJson : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ =
        std::filesystem::temp_directory_path() /
        (std::string("fleetpick-report-json-") + info->name() + "-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  // Loads `content` from a file named r.json; returns the error ("" if ok).
  std::string load_error(const std::string& content) {
    std::ofstream(file(), std::ios::binary) << content;
    auto r = load_report_data(file());
    return r.ok() ? "" : r.error().message;
  }
  std::string file() const { return (dir_ / "r.json").string(); }
  std::filesystem::path dir_;
};

TEST_F(ReportJson, NumberBeyondDoubleIsAnErrorWithPositionAndKey) {
  // 1e400 used to abort with an uncaught nlohmann out_of_range.
  EXPECT_EQ(load_error("{\"schema\": \"fleetpick.report/1\",\n \"kpis\": {\"units\": 1e400}}"),
            file() + ":2:24: invalid JSON: number overflow parsing '1e400' (at key 'kpis.units')");
  EXPECT_EQ(load_error("[1, -1e999]"),
            file() + ":1:10: invalid JSON: number overflow parsing '-1e999' (at key '[1]')");
  // An integer too wide for 64 bits is read as a double, and this one too
  // wide for that as well.
  EXPECT_NE(load_error("{\"seed\": 1" + std::string(400, '0') + "}")
                .find(file() + ":1:410: invalid JSON: number overflow parsing"),
            std::string::npos);
}

TEST_F(ReportJson, LargeButFiniteNumbersParse) {
  // Parsed, then rejected by the schema check, not by the parser.
  const std::string e = load_error("{\"x\": 1.7e308, \"y\": -1e-320, \"z\": 18446744073709551615}");
  EXPECT_EQ(e, file() + ": key 'schema': missing");
}

TEST_F(ReportJson, DeepNestingIsRefusedBeforeParsing) {
  // 100k nested arrays used to overflow the stack (SIGSEGV).
  const std::string deep = std::string(100'000, '[') + std::string(100'000, ']');
  EXPECT_EQ(load_error(deep), file() + ":1:65: invalid report data: nested deeper than 64 levels");
  std::string objects;
  for (int i = 0; i < 100'000; ++i) objects += "{\"a\":\n";
  EXPECT_EQ(load_error(objects),
            file() + ":65:1: invalid report data: nested deeper than 64 levels");
  // Unbalanced and never closed: still refused by the scan, not the parser.
  EXPECT_EQ(load_error(std::string(1'000'000, '[')),
            file() + ":1:65: invalid report data: nested deeper than 64 levels");
}

TEST_F(ReportJson, NestingUpToTheLimitParses) {
  const std::string at_limit = std::string(64, '[') + std::string(64, ']');
  EXPECT_EQ(load_error(at_limit),
            file() + ": expected a JSON object at the top level, got an array");
}

TEST_F(ReportJson, BracketsInsideStringsDoNotCount) {
  const std::string text = "{\"schema\": \"fleetpick.report/0\", \"title\": \"" +
                           std::string(500, '[') + "\\\"" + std::string(500, '{') + "\"}";
  EXPECT_EQ(load_error(text),
            file() + ": key 'schema': expected \"fleetpick.report/1\", got \"fleetpick.report/0\"");
}

TEST_F(ReportJson, DuplicateKeyIsAnError) {
  EXPECT_EQ(load_error("{\"schema\": \"fleetpick.report/1\", \"layout\": {\"name\": \"a\", "
                       "\"name\": \"b\"}}"),
            file() + ": invalid JSON: the key appears twice (at key 'layout.name')");
}

TEST_F(ReportJson, SyntaxErrorsNameTheKeyBeingRead) {
  EXPECT_EQ(load_error("{\"layout\": {\"bounds\": [1, 2,, 3]}}"),
            file() +
                ":1:29: invalid JSON: syntax error while parsing value - unexpected ','; expected "
                "'[', '{', or a literal (at key 'layout.bounds[2]')");
  EXPECT_EQ(load_error(""), file() +
                                ":1:1: invalid JSON: syntax error while parsing value - unexpected "
                                "end of input; expected '[', '{', or a literal");
  EXPECT_NE(load_error("{\"t\": \"\xff\"}").find(file() + ":1:8: invalid JSON: syntax error"),
            std::string::npos);
}

TEST_F(ReportJson, TheFixturesStillLoad) {
  for (const char* name : {"simulate.json", "compare.json"}) {
    SCOPED_TRACE(name);
    auto r = load_report_data(kFixtures + name);
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ(*r, json::parse(read_file(kFixtures + name)));
  }
}

// Pointers to the nodes of doc, skipping array elements after the second
// (long arrays repeat one shape; this keeps the test fast).
void collect(const json& node, const json::json_pointer& at, std::vector<json::json_pointer>& out) {
  out.push_back(at);
  if (node.is_object()) {
    for (const auto& [k, v] : node.items()) collect(v, at / k, out);
  } else if (node.is_array()) {
    for (size_t i = 0; i < node.size() && i < 2; ++i) collect(node[i], at / i, out);
  }
}

TEST(ReportDataTypes, EveryKeyWithAWrongTypeIsAnErrorNotAnException) {
  const std::vector<json> replacements = {nullptr,
                                          true,
                                          "text",
                                          1.5,
                                          -7,
                                          json::array(),
                                          json::object(),
                                          json::array({1, "a"}),
                                          json::object({{"a", 1}}),
                                          18446744073709551615ULL,
                                          -9223372036854775807LL - 1};
  size_t checked = 0, rejected = 0;
  for (const char* name : {"simulate.json", "compare.json"}) {
    json doc = json::parse(read_file(kFixtures + name));
    const json original = doc;
    std::vector<json::json_pointer> nodes;
    collect(doc, json::json_pointer(), nodes);
    for (const auto& at : nodes) {
      const json saved = doc[at];
      for (const json& value : replacements) {
        doc[at] = value;  // in place, restored below: copying the whole document is slow
        Status s;
        ASSERT_NO_THROW(s = validate_report_data(doc, name))
            << name << " " << at.to_string() << " = " << value.dump();
        ++checked;
        if (!s.ok()) {
          ++rejected;
          EXPECT_EQ(s.error().message.rfind(std::string(name) + ": ", 0), 0u) << s.error().message;
        } else if (value.is_string()) {
          // Accepted documents must render (one replacement is enough: the
          // page only reads the title).
          ASSERT_NO_THROW((void)render_html_report(doc)) << at.to_string();
        }
      }
      doc[at] = saved;
    }
    ASSERT_EQ(doc, original);
  }
  EXPECT_GT(checked, 5000u);
  EXPECT_GT(rejected, checked / 3);  // most wrong types are caught
}

TEST(ReportDataTypes, WrongTypesOfRequiredNumbersNameTheKey) {
  json doc = json::parse(read_file(kFixtures + "simulate.json"));
  doc["layout"]["bounds"]["max_x"] = "wide";
  const Status s = validate_report_data(doc, "r.json");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message,
            "r.json: key 'layout.bounds.max_x': expected a number, got a string");
}

}  // namespace
}  // namespace fleetpick
