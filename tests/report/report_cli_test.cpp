// `fleetpick report --data` on broken report data through the real binary:
// exit 1, a message naming the file, and no page written.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "apps/cli_runner.h"

namespace fleetpick {
namespace {

using ::testing::HasSubstr;

class ReportCli : public clitest::CliTest {
 protected:
  // Runs `report` on `content`; expects exit 1, the file named, no output.
  std::string expect_refused(const std::string& content) {
    const std::string data = write("bad.json", content);
    const clitest::CliRun r = run("report --data " + data + " --out " + path("out.html"));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_THAT(r.err, HasSubstr("fleetpick report: " + data));
    EXPECT_FALSE(std::filesystem::exists(path("out.html")));
    return r.err;
  }
};

TEST_F(ReportCli, NumberOverflow) {
  EXPECT_THAT(
      expect_refused("{\"kpis\": {\"units\": 1e400}}"),
      HasSubstr(":1:24: invalid JSON: number overflow parsing '1e400' (at key 'kpis.units')"));
}

TEST_F(ReportCli, DeepNesting) {
  EXPECT_THAT(expect_refused(std::string(100'000, '[') + std::string(100'000, ']')),
              HasSubstr(":1:65: invalid report data: nested deeper than 64 levels"));
  EXPECT_THAT(expect_refused("{\"a\": " + std::string(100'000, '{')), HasSubstr("nested deeper"));
}

TEST_F(ReportCli, WrongTypes) {
  EXPECT_THAT(expect_refused("{\"schema\": 1}"),
              HasSubstr("key 'schema': expected a string, got an integer"));
  EXPECT_THAT(expect_refused("[\"fleetpick.report/1\"]"),
              HasSubstr("expected a JSON object at the top level, got an array"));
  EXPECT_THAT(expect_refused("{\"schema\": \"fleetpick.report/1\", \"kind\": \"simulate\", "
                             "\"layout\": {\"bounds\": {\"min_x\": 0, \"min_y\": 0, \"max_x\": "
                             "\"10\", \"max_y\": 5}, \"fiducials\": []}, \"kpis\": {}}"),
              HasSubstr("key 'layout.bounds.max_x': expected a number, got a string"));
}

TEST_F(ReportCli, DuplicateKeySyntaxErrorAndEmptyFile) {
  EXPECT_THAT(expect_refused("{\"schema\": \"a\", \"schema\": \"b\"}"),
              HasSubstr("the key appears twice (at key 'schema')"));
  EXPECT_THAT(expect_refused("{\"schema\": }"), HasSubstr(":1:12: invalid JSON: syntax error"));
  EXPECT_THAT(expect_refused(""), HasSubstr(":1:1: invalid JSON: syntax error"));
}

}  // namespace
}  // namespace fleetpick
