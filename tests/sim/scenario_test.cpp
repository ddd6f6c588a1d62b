#include "fleetpick/sim/scenario.h"

#include <gtest/gtest.h>

namespace fleetpick::sim {
namespace {

TEST(Scenario, DurationsParseWithUnits) {
  EXPECT_EQ(*parse_duration("90s"), Millis{90'000});
  EXPECT_EQ(*parse_duration("1.5min"), Millis{90'000});
  EXPECT_EQ(*parse_duration("8h"), Millis{8 * 3'600'000});
  EXPECT_EQ(*parse_duration("250ms"), Millis{250});
  EXPECT_EQ(*parse_duration("12"), Millis{12'000});
  EXPECT_FALSE(parse_duration("12 parsecs").ok());
  EXPECT_FALSE(parse_duration("-3s").ok());
  EXPECT_FALSE(parse_duration("").ok());
}

TEST(Scenario, PrintedScenarioLoadsBackToTheSameScenario) {
  const Scenario base = default_scenario();
  const std::string yaml = scenario_to_yaml(base);
  const Scenario fresh = default_scenario();
  auto again = apply_scenario_yaml(fresh, yaml, "printed.yaml");
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(scenario_to_yaml(*again), yaml);
}

TEST(Scenario, SetOverridesAKey) {
  auto s = apply_override(default_scenario(), "policy.max_dwell=120s");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->policy.max_dwell, Millis{120'000});
  auto d = apply_override(*s, "pickers.pick_time_per_line={dist: uniform, lo: 2s, hi: 4s}");
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_TRUE(std::holds_alternative<Uniform>(d->pickers.pick_time_per_line_s));
}

TEST(Scenario, UnknownKeyIsNamedWithFileAndLine) {
  auto s =
      apply_scenario_yaml(default_scenario(), "robots:\n  count: 3\n  speeed: 2\n", "site.yaml");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("site.yaml:3:3: robots.speeed: unknown key"), std::string::npos)
      << s.error().message;
}

TEST(Scenario, WrongTypesAndValuesNameTheKey) {
  struct Case {
    const char* yaml;
    const char* expected;
  };
  const Case cases[] = {
      {"robots:\n  count: many\n",
       "site.yaml:2:10: robots.count: expected an integer in 1..100000, got 'many'"},
      {"policy:\n  max_dwell: soon\n", "policy.max_dwell: expected a duration"},
      {"policy:\n  rule: fastest\n", "policy.rule:"},
      {"pickers:\n  pick_time_per_line: {dist: gamma, mean: 3s}\n",
       "pickers.pick_time_per_line.dist: expected one of"},
      {"pickers:\n  pick_time_per_line: {dist: triangular, lo: 5s, mode: 1s, hi: 9s}\n",
       "triangular needs"},
      {"orders:\n  profile: [{from: 1h, factor: 1}]\n",
       "orders.profile[0].from: expected 0s: the first piece starts at the shift start"},
      {"robots: [1, 2]\n", "robots: expected a mapping"},
      {"shift: 8h\n  bad indent: [\n", "site.yaml:2:"},
      {"order_server:\n  totes_per_robot: 0\n",
       "order_server.totes_per_robot: expected an integer in 1..64"},
      {"robots:\n  speed: -1\n",
       "site.yaml:2:10: robots.speed: expected a speed in 0.05..5 m/s, got '-1'"},
      // Keys of shift length need a unit: "shift: 2" is never 2 seconds.
      {"shift: 2\n", "site.yaml:1:8: shift: '2' has no unit: write 2h, 2min or 2s"},
      {"warm_up: 1.5\n", "warm_up: '1.5' has no unit"},
      {"orders:\n  due_after: 30\n", "orders.due_after: '30' has no unit"},
      {"orders:\n  profile: [{from: 0, factor: 1}, {from: 4, factor: 2}]\n",
       "orders.profile[1].from: '4' has no unit: write 4h, 4min or 4s"},
      // Bytes that are not UTF-8 (they once crashed the JSON writer later).
      {"seed: 3\nname: \"\xFF\xFE\"\n", "site.yaml:2:8: expected UTF-8 text, got the byte 0xFF"},
  };
  for (const auto& c : cases) {
    auto s = apply_scenario_yaml(default_scenario(), c.yaml, "site.yaml");
    ASSERT_FALSE(s.ok()) << c.yaml;
    EXPECT_NE(s.error().message.find(c.expected), std::string::npos)
        << "got: " << s.error().message;
  }
}

// YAML saved as UTF-16 (a byte-order mark, then two bytes a character) is
// named for what it is.
TEST(Scenario, AFileInUtf16IsRefusedAsSuch) {
  const std::string utf16(
      "\xFF\xFE"
      "s\0e\0e\0d\0",
      10);  // "seed"
  auto s = apply_scenario_yaml(default_scenario(), utf16, "site.yaml");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message,
            "site.yaml:1:1: expected UTF-8 text, got a UTF-16 or UTF-32 byte-order mark: save the "
            "file as UTF-8");
}

// yaml-cpp alone reads the first document of a file and drops the rest.
TEST(Scenario, ASecondYamlDocumentIsRefused) {
  auto s = apply_scenario_yaml(default_scenario(), "seed: 3\n---\nseed: 4\n", "site.yaml");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message,
            "site.yaml:3:1: a second YAML document (after '---'): expected one document per file");
  // A leading '---', or a trailing one with nothing after it, is one document.
  auto leading = apply_scenario_yaml(default_scenario(), "---\nseed: 3\n---\n", "site.yaml");
  ASSERT_TRUE(leading.ok()) << leading.error().message;
  EXPECT_EQ(leading->seed, 3u);
  // Content on the marker's line, and after an end marker, is a second one.
  EXPECT_EQ(
      apply_scenario_yaml(default_scenario(), "seed: 3\n--- {seed: 4}\n", "s.yaml").error().message,
      "s.yaml:2:1: a second YAML document (after '---'): expected one document per file");
  EXPECT_FALSE(apply_scenario_yaml(default_scenario(), "seed: 3\n...\nseed: 4\n", "s.yaml").ok());
  EXPECT_TRUE(
      apply_scenario_yaml(default_scenario(), "%YAML 1.2\n---\nseed: 3\n# end\n", "s.yaml").ok());
  // yaml-cpp's LoadAll never returned on this input (the fuzzers' find).
  const std::string hang =
      "{seed: 9, shift: 30min, eed\x13 9, shift: 30min30min, eed\x13 9, shift: 30min, policy: "
      "{max_dwell: 45s,i sultrue}}\n, policy: {max_dwell: 45s,i sultrue}}\n";
  EXPECT_FALSE(apply_scenario_yaml(default_scenario(), hang, "s.yaml").ok());
}

// A quoted scalar is a string: a count or a switch written so is refused,
// naming the key; a distance with its unit is text either way.
TEST(Scenario, AQuotedNumberOrSwitchIsRefused) {
  auto count = apply_scenario_yaml(default_scenario(), "robots:\n  count: \"12\"\n", "site.yaml");
  ASSERT_FALSE(count.ok());
  EXPECT_EQ(count.error().message,
            "site.yaml:2:10: robots.count: expected an integer in 1..100000, got the quoted "
            "string \"12\": write it without quotes");
  auto on = apply_scenario_yaml(default_scenario(), "policy:\n  skipping: 'false'\n", "site.yaml");
  ASSERT_FALSE(on.ok());
  EXPECT_NE(on.error().message.find("policy.skipping: expected true or false, got the quoted"),
            std::string::npos)
      << on.error().message;
  auto bare = apply_scenario_yaml(default_scenario(), "policy:\n  radius: \"10\"\n", "site.yaml");
  EXPECT_FALSE(bare.ok());
  auto with_unit =
      apply_scenario_yaml(default_scenario(), "policy:\n  radius: \"12m\"\n", "site.yaml");
  ASSERT_TRUE(with_unit.ok()) << with_unit.error().message;
  EXPECT_DOUBLE_EQ(with_unit->policy.region_radius_m, 12.0);
}

// As a key repeated in a file is, rather than the last one silently winning.
TEST(Scenario, ARepeatedSetIsRefused) {
  auto s = resolve_scenario("", {"robots.count=3", "seed=2", "robots.count=5"});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(
      s.error().message,
      "--set robots.count: given twice ('robots.count=3' and 'robots.count=5'): give it once");
  EXPECT_TRUE(resolve_scenario("", {"robots.count=3", "pickers.count=3"}).ok());
}

// A bare 0 is 0 in any unit, and short durations take bare seconds.
TEST(Scenario, BareZeroAndBareSecondsOfShortKeysAreTaken) {
  auto s = apply_scenario_yaml(
      default_scenario(),
      "warm_up: 0\norders:\n  profile: [{from: 0, factor: 1}, {from: 1h, factor: 2}]\n"
      "policy:\n  max_dwell: 45\n",
      "site.yaml");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->warm_up, Millis{0});
  EXPECT_EQ(s->policy.max_dwell, Millis{45'000});
}

TEST(Scenario, BadOverridesAreRejected) {
  EXPECT_FALSE(apply_override(default_scenario(), "policy.max_dwell").ok());
  EXPECT_FALSE(apply_override(default_scenario(), "policy.nope=1").ok());
  EXPECT_FALSE(apply_override(default_scenario(), "=3").ok());
  auto bad = apply_override(default_scenario(), "robots.count=0");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("robots.count"), std::string::npos);
}

}  // namespace
}  // namespace fleetpick::sim
