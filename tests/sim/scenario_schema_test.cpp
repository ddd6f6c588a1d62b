// The scenario schema: one declaration per key drives reading, writing, the
// checks and docs/scenario.md. These tests hold the schema to that contract
// and pin the hardening findings at the API level (the CLI-level regression
// tests are in tests/apps/scenario_cli_test.cpp).
#include "fleetpick/sim/scenario_schema.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "fleetpick/sim/output.h"
#include "fleetpick/sim/scenario.h"

namespace fleetpick::sim {
namespace {

using ::testing::HasSubstr;

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string error_of(const Result<Scenario>& s) {
  return s.ok() ? std::string("(accepted)") : s.error().message;
}

TEST(ScenarioSchema, DocsAreGeneratedFromTheSchemaAndCurrent) {
  const std::string doc = read_file(FLEETPICK_SOURCE_DIR "/docs/scenario.md");
  const std::string begin_marker = "<!-- BEGIN GENERATED";
  const std::string end_marker = "<!-- END GENERATED";
  const size_t begin = doc.find(begin_marker);
  const size_t end = doc.find(end_marker);
  ASSERT_NE(begin, std::string::npos) << "docs/scenario.md lost its GENERATED markers";
  ASSERT_NE(end, std::string::npos);
  const size_t body = doc.find('\n', begin) + 1;
  EXPECT_EQ(doc.substr(body, end - body), scenario_reference_markdown())
      << "docs/scenario.md is stale: run scripts/update-docs";
}

TEST(ScenarioSchema, EveryKeyIsDeclaredOnceAndDocumented) {
  std::set<std::string> paths;
  for (const KeyDef& key : scenario_schema()) {
    EXPECT_TRUE(paths.insert(key.path).second) << "declared twice: " << key.path;
    EXPECT_FALSE(key.type.empty()) << key.path;
    EXPECT_EQ(find_scenario_key(key.path), &key);
    const std::string markdown = scenario_reference_markdown();
    EXPECT_THAT(markdown, HasSubstr("| `" + key.path + "` |"));
  }
  EXPECT_GT(paths.size(), 60u);
  EXPECT_EQ(find_scenario_key("robots"), nullptr);  // a group, not a key
  EXPECT_EQ(find_scenario_key("robots.speeed"), nullptr);
}

TEST(ScenarioSchema, EveryKeyWritesWhatItReadsBack) {
  // A scenario with every key away from its default where the type allows.
  Scenario changed = default_scenario();
  for (const char* set :
       {"name=edited", "seed=77", "shift=2h", "layout.routing_resolution=0.25",
        "layout.generate.aisles=7", "layout.generate.packing_at=[10, 2]",
        "layout.slotting.sku_count=100", "orders.rate_per_hour=321.5",
        "orders.lines_per_order={dist: poisson, mean: 2.5, min: 1}",
        "orders.units_per_line={dist: uniform, lo: 1, hi: 4}",
        "pickers.pick_time_per_line={dist: triangular, lo: 1s, mode: 2500ms, hi: 4s}",
        "policy.rule=weighted", "policy.max_dwell=2min", "output.event_log=true",
        "induction.time={dist: empirical, values: [1s, 2s, 3.5s]}"}) {
    auto next = apply_override(changed, set);
    ASSERT_TRUE(next.ok()) << set << ": " << next.error().message;
    changed = *next;
  }
  const std::string yaml = scenario_to_yaml(changed);
  auto again = apply_scenario_yaml(default_scenario(), yaml, "<printed>");
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(scenario_to_yaml(*again), yaml);
  for (const KeyDef& key : scenario_schema()) {
    YAML::Emitter a, b;
    a << key.write(changed);
    b << key.write(*again);
    EXPECT_EQ(std::string(a.c_str()), std::string(b.c_str())) << key.path;
  }
}

TEST(ScenarioSchema, IntegersOutsideTheirRangeNeverNarrowIntoTheField) {
  // 2^32 passed the old int64 check and became 0 as int (SIGFPE on zones).
  const std::pair<const char*, const char*> cases[] = {
      {"pickers.zones=4294967296",
       "pickers.zones: expected an integer in 1..1000, got '4294967296'"},
      {"pickers.zones=2147483647", "pickers.zones: expected an integer in 1..1000"},
      {"induction.lanes=4294967296", "induction.lanes: expected an integer in 1..1000"},
      {"packing.lanes=0", "packing.lanes: expected an integer in 1..1000"},
      {"induction.staff=-1", "induction.staff: expected an integer in 0..1000"},
      {"packing.staff=1001", "packing.staff: expected an integer in 0..1000"},
      {"layout.generate.aisles=4294967297", "layout.generate.aisles: expected an integer in 1..99"},
      {"policy.max_skips_per_item=4294967296",
       "policy.max_skips_per_item: expected an integer in 0..1000"},
      {"robots.count=99999999999999999999", "robots.count: expected an integer in 1..100000"},
      {"seed=-1", "seed: expected an integer in 0..9223372036854775807"},
      {"order_server.totes_per_robot=1.5",
       "order_server.totes_per_robot: expected an integer in 1..64"},
  };
  for (const auto& [set, expected] : cases)
    EXPECT_THAT(error_of(apply_override(default_scenario(), set)), HasSubstr(expected)) << set;
}

TEST(ScenarioSchema, NumbersAndDurationsHaveCeilingsAndFloors) {
  const std::pair<const char*, const char*> cases[] = {
      {"robots.speed=1e-300", "robots.speed: expected a speed in 0.05..5 m/s, got '1e-300'"},
      {"pickers.speed=0", "pickers.speed: expected a speed in 0.05..5 m/s"},
      {"layout.generate.station_zone_depth=1e12",
       "layout.generate.station_zone_depth: expected a distance in 2..1000 m"},
      {"shift=87600h", "shift: expected a duration in 1s..168h"},
      {"orders.rate_per_hour=1e12", "orders.rate_per_hour: expected a number in 0..1000000"},
      {"policy.radius=0", "policy.radius: expected a distance in 0.1..1000 m, got '0'"},
      {"policy.max_dwell=0s", "policy.max_dwell: expected a duration in 1s..1h"},
      {"orders.lines_per_order={dist: geometric, mean: 1e300}",
       "orders.lines_per_order.mean: expected a mean in 1..1000"},
      {"orders.units_per_line={dist: uniform, lo: 1, hi: 9223372036854775807}",
       "orders.units_per_line.hi: expected an integer in 1..100000, got"},
      {"pickers.pick_time_per_line={dist: exponential, mean: 1e9}",
       "pickers.pick_time_per_line.mean: expected a duration in 0s..1h"},
      {"layout.generate.induction_at=[1e9, 0]",
       "layout.generate.induction_at[0]: expected a coordinate"},
      {"orders.priority_share=1.5", "orders.priority_share: expected a number in 0..1"},
      {"layout.routing_resolution=nan",
       "layout.routing_resolution: expected a distance in 0.05..5 m"},
  };
  for (const auto& [set, expected] : cases)
    EXPECT_THAT(error_of(apply_override(default_scenario(), set)), HasSubstr(expected)) << set;
}

TEST(ScenarioSchema, MemoryHeavyScenariosAreRefusedWithTheEstimate) {
  // Each value is within its own range; the combination would not fit.
  // The default profile: 8 factor-hours in the first 8 h, then 0.9 for 92 h.
  auto s = resolve_scenario("", {"orders.rate_per_hour=1000000", "shift=100h"});
  EXPECT_THAT(error_of(s), HasSubstr("orders.rate_per_hour: 1000000 orders/h over a 100h shift "
                                     "release about 9.08e+07 orders"));
  // Under saturation the pool follows the pickers, not the rate.
  s = resolve_scenario("", {"orders.saturation=true", "pickers.count=2000", "robots.count=6000",
                            "shift=8h", "orders.rate_per_hour=1"});
  EXPECT_THAT(error_of(s), HasSubstr("orders.saturation: the pool for 2000 pickers over a 8h shift "
                                     "is about"));
  EXPECT_THAT(error_of(s), HasSubstr("lower pickers.count or shift"));
  s = resolve_scenario("", {"orders.rate_per_hour=200000", "orders.lines_per_order=1000"});
  EXPECT_THAT(error_of(s), HasSubstr("orders.lines_per_order: about"));
  s = resolve_scenario("", {"orders.rate_per_hour=100000", "orders.lines_per_order=20",
                            "orders.units_per_line=10000"});
  EXPECT_THAT(error_of(s), HasSubstr("orders.units_per_line: about"));
  s = resolve_scenario("",
                       {"output.time_series_interval=1s", "shift=168h", "orders.rate_per_hour=1"});
  EXPECT_TRUE(s.ok()) << error_of(s);  // 604800 bins: within the bound
}

TEST(ScenarioSchema, DuplicateKeysAreRefusedWithBothLines) {
  auto s =
      apply_scenario_yaml(default_scenario(), "robots:\n  count: 3\n  count: 4\n", "site.yaml");
  EXPECT_THAT(error_of(s),
              HasSubstr("site.yaml:3:3: robots.count: duplicate key (first given at line 2)"));
  s = apply_scenario_yaml(default_scenario(), "policy:\n  max_dwell: 60s\npolicy:\n  radius: 5\n",
                          "site.yaml");
  EXPECT_THAT(error_of(s), HasSubstr("site.yaml:3:1: policy: duplicate key"));
  s = apply_scenario_yaml(default_scenario(),
                          "induction:\n  time: {dist: fixed, value: 1s, value: 2s}\n", "site.yaml");
  EXPECT_THAT(error_of(s), HasSubstr("induction.time.value: duplicate key"));
}

TEST(ScenarioSchema, AFolderOrAnEmptyFileIsNotTheDefault) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("fleetpick-schema-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  EXPECT_THAT(error_of(load_scenario_file(dir.string())),
              HasSubstr("is a folder, expected a scenario YAML file"));
  EXPECT_THAT(error_of(resolve_scenario(dir.string(), {})), HasSubstr("is a folder"));
  const auto empty = dir / "empty.yaml";
  std::ofstream(empty) << "# only a comment\n";
  EXPECT_THAT(error_of(load_scenario_file(empty.string())),
              HasSubstr("empty.yaml: the file is empty"));
  EXPECT_THAT(error_of(resolve_scenario(empty.string(), {})), HasSubstr("the file is empty"));
  std::filesystem::remove_all(dir);
}

TEST(ScenarioSchema, OverridesAreJudgedTogether) {
  // The first --set alone is invalid (folder needs a path); together they are
  // valid, so the cross-key check must not blame the first one.
  auto s = resolve_scenario("", {"layout.source=folder", "layout.path=site/"});
  ASSERT_TRUE(s.ok()) << error_of(s);
  EXPECT_EQ(s->layout.path, "site/");
  s = resolve_scenario("", {"layout.source=folder"});
  EXPECT_THAT(error_of(s), HasSubstr("layout.path: required when layout.source is folder"));
  // A per-key error names the --set that caused it, not another.
  s = resolve_scenario("", {"robots.count=5", "pickers.zones=0", "robots.speed=2"});
  EXPECT_THAT(error_of(s), HasSubstr("--set pickers.zones=0: pickers.zones: expected"));
}

TEST(ScenarioSchema, GroupsCanBeSetWholeAndUnknownPathsListTheirSiblings) {
  auto s = apply_override(default_scenario(), "policy.weights={population: 2, ratio: 0}");
  ASSERT_TRUE(s.ok()) << error_of(s);
  EXPECT_EQ(s->policy.weights.population, 2);
  EXPECT_EQ(s->policy.weights.ratio, 0);
  EXPECT_EQ(s->policy.weights.density, 1);  // untouched
  EXPECT_THAT(error_of(apply_override(default_scenario(), "robots.speeed=1")),
              HasSubstr("robots.speeed: unknown key (did you mean 'robots.speed'?) (expected "
                        "one of count, speed, dock_time, departure_time)"));
  // A slip in the section: the closest key, and the sections there are.
  EXPECT_THAT(error_of(apply_override(default_scenario(), "robot.count=3")),
              HasSubstr("robot.count: unknown key (did you mean 'robots.count'?) (expected a key "
                        "starting with one of name, seed, shift,"));
  // Nothing close: no guess.
  EXPECT_THAT(error_of(apply_override(default_scenario(), "fleet.size=3")),
              HasSubstr("fleet.size: unknown key (expected a key starting with"));
  EXPECT_THAT(error_of(apply_override(default_scenario(), "policy..radius=1")),
              HasSubstr("empty key component"));
  EXPECT_THAT(error_of(apply_override(default_scenario(), "robots=3")),
              HasSubstr("robots: expected a mapping"));
}

TEST(ScenarioSchema, RelativePathsInAFileResolveAgainstItsFolder) {
  auto s = apply_scenario_yaml(default_scenario(), "layout:\n  source: folder\n  path: site\n",
                               "conf/a/s.yaml");
  ASSERT_TRUE(s.ok()) << error_of(s);
  EXPECT_EQ(s->layout.path, "conf/a/site");
  s = apply_override(default_scenario(), "orders.csv=o.csv");  // command line: the current folder
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->orders.csv, "o.csv");
}

// Written back as the file gave them: the same file read from two folders
// (serev/busy.yaml from /tmp, busy.yaml from /tmp/serev) is one scenario,
// with one hash and so one run id. It once wrote the resolved path, which
// moved with the current folder.
TEST(ScenarioSchema, PathsAreWrittenAsTheFileGaveThem) {
  const std::string text = "layout:\n  source: folder\n  path: site\n";
  auto from_above = apply_scenario_yaml(default_scenario(), text, "serev/busy.yaml");
  auto from_inside = apply_scenario_yaml(default_scenario(), text, "busy.yaml");
  ASSERT_TRUE(from_above.ok() && from_inside.ok());
  EXPECT_EQ(from_above->layout.path, "serev/site");  // resolved, for use
  EXPECT_EQ(scenario_to_yaml(*from_above), scenario_to_yaml(*from_inside));
  EXPECT_EQ(scenario_sha256(*from_above), scenario_sha256(*from_inside));
  EXPECT_NE(scenario_to_yaml(*from_above).find("path: site\n"), std::string::npos);
  // A --set path is the current folder's: on top of a file it is absolute,
  // also when the file gave no path of its own.
  auto set = apply_override(*from_above, "orders.csv=o.csv");
  ASSERT_TRUE(set.ok());
  EXPECT_TRUE(std::filesystem::path(set->orders.csv).is_absolute()) << set->orders.csv;
  auto no_paths = apply_scenario_yaml(default_scenario(), "seed: 2\n", "serev/busy.yaml");
  ASSERT_TRUE(no_paths.ok());
  auto set_on_it = apply_override(*no_paths, "orders.csv=o.csv");
  ASSERT_TRUE(set_on_it.ok());
  EXPECT_TRUE(std::filesystem::path(set_on_it->orders.csv).is_absolute());
  // --print-scenario writes absolute paths: loadable from anywhere.
  const std::string printed = scenario_to_yaml_with_absolute_paths(*from_above);
  EXPECT_NE(printed.find("path: " + (std::filesystem::current_path() / "serev/site").string()),
            std::string::npos)
      << printed;
}

}  // namespace
}  // namespace fleetpick::sim
