// The gates the policy owns (issue 10): when to ask first, re-asking after
// keep-waiting, a picker en route, the skip limit, the adaptive maximum dwell
// and validation of the new fields.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "fleetpick/dwell/policy.h"

namespace fleetpick {
namespace {

// Three items 50 m apart, nobody around: every region rule can skip.
struct Scene {
  std::vector<PolicyItem> items{PolicyItem{0, {0, 0}, 100, 0}, PolicyItem{1, {50, 0}, 100, 0},
                                PolicyItem{2, {100, 0}, 100, 0}};
  std::vector<Point2> robots{{50, 1}}, pickers{{100, 1}}, active;
  std::optional<Millis> eta;
  std::optional<SiteLoad> load;
  DwellSnapshot snapshot(Millis dwell) const {
    DwellSnapshot s{dwell, items, robots, pickers, active};
    s.picker_eta = eta;
    s.load = load;
    return s;
  }
};

DwellPolicyDef region_def() {
  DwellPolicyDef def;
  def.rule = NextItemRule::kOperatorPopulation;
  return def;
}

std::optional<Millis> recheck_of(const DwellDecision& d) {
  const auto* wait = std::get_if<KeepWaiting>(&d);
  if (wait == nullptr) {
    ADD_FAILURE() << "skipped, expected to keep waiting";
    return std::nullopt;
  }
  return wait->recheck_after;
}

const Millis kSec{1000};

// ---- first_check ----

TEST(FirstCheck, AsksAtMaxDwellWhenASkipIsPossible) {
  const DwellPolicyDef def = region_def();
  EXPECT_EQ(first_check(def, ArrivalContext{3, 0}), def.max_dwell);
  EXPECT_EQ(first_check(def, ArrivalContext{2, 0}), def.max_dwell);
}

TEST(FirstCheck, NeverAsksWhenNoSkipCanHappen) {
  DwellPolicyDef def = region_def();
  EXPECT_EQ(first_check(def, ArrivalContext{1, 0}), std::nullopt);  // last item (¶0065)
  EXPECT_EQ(first_check(def, ArrivalContext{0, 0}), std::nullopt);
  EXPECT_EQ(first_check(def, ArrivalContext{3, 1}), std::nullopt);  // default limit 1 reached
  def.max_skips_per_item = 0;                                       // unlimited
  EXPECT_EQ(first_check(def, ArrivalContext{3, 50}), def.max_dwell);
  def.skipping_enabled = false;
  EXPECT_EQ(first_check(def, ArrivalContext{3, 0}), std::nullopt);
}

TEST(FirstCheck, AgreesWithDecide) {
  // Asking at first_check's time must not find the limit unreached, and a
  // nullopt must mean decide never skips.
  for (bool enabled : {false, true}) {
    for (int limit : {0, 1, 2}) {
      for (size_t n : {size_t{1}, size_t{2}, size_t{3}}) {
        for (int skipped : {0, 1, 2, 3}) {
          DwellPolicyDef def = region_def();
          def.skipping_enabled = enabled;
          def.max_skips_per_item = limit;
          Scene scene;
          scene.items.resize(n);
          scene.items[0].times_skipped = skipped;
          const std::optional<Millis> at = first_check(def, ArrivalContext{n, skipped});
          if (!at) {
            EXPECT_EQ(recheck_of(decide(def, scene.snapshot(Millis{86'400'000}))), std::nullopt);
            continue;
          }
          EXPECT_EQ(recheck_of(decide(def, scene.snapshot(*at - Millis{1}))), Millis{1});
          EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(*at))));
        }
      }
    }
  }
}

// ---- keep waiting and re-asking ----

TEST(Recheck, BelowTheLimitSaysHowLongUntilTheLimit) {
  const DwellPolicyDef def = region_def();
  const Scene scene;
  EXPECT_EQ(recheck_of(decide(def, scene.snapshot(Millis{0}))), def.max_dwell);
  EXPECT_EQ(recheck_of(decide(def, scene.snapshot(Millis{30'000}))), Millis{60'000});
}

TEST(Recheck, NoFurtherQuestionWhenNoSkipCanEverHappen) {
  DwellPolicyDef def = region_def();
  Scene scene;
  scene.items[0].times_skipped = 1;  // default limit 1
  EXPECT_EQ(recheck_of(decide(def, scene.snapshot(Millis{0}))), std::nullopt);
  EXPECT_EQ(recheck_of(decide(def, scene.snapshot(Millis{500'000}))), std::nullopt);
  scene.items.resize(1);
  scene.items[0].times_skipped = 0;
  EXPECT_EQ(recheck_of(decide(def, scene.snapshot(Millis{500'000}))), std::nullopt);
}

TEST(Recheck, DefaultIntervalIsFifteenSecondsAndValid) {
  EXPECT_EQ(DwellPolicyDef{}.recheck_interval, Millis{15'000});
}

TEST(Recheck, ACallerFollowingTheAnswersSkipsOnceThePickerIsRedirected) {
  // The caller's protocol: ask at first_check, then after each recheck_after.
  // A picker is en route with a shrinking ETA until, at 120 s, it is sent
  // elsewhere; the next question skips.
  const DwellPolicyDef def = region_def();
  Scene scene;
  std::vector<Millis> asked;
  std::optional<Millis> next = first_check(def, ArrivalContext{scene.items.size(), 0});
  std::optional<DwellDecision> last;
  while (next && asked.size() < 20) {
    const Millis t = *next;
    asked.push_back(t);
    scene.eta = t < Millis{120'000} ? std::optional<Millis>(Millis{200'000} - t) : std::nullopt;
    last = decide(def, scene.snapshot(t));
    const auto* wait = std::get_if<KeepWaiting>(&*last);
    next = wait && wait->recheck_after ? std::optional<Millis>(t + *wait->recheck_after)
                                       : std::nullopt;
  }
  EXPECT_EQ(asked, (std::vector<Millis>{Millis{90'000}, Millis{105'000}, Millis{120'000}}));
  ASSERT_TRUE(last.has_value());
  EXPECT_TRUE(std::holds_alternative<SkipTo>(*last));
}

// ---- a picker en route ----

TEST(EnRoute, ByDefaultARobotWaitsForItsPickerAndAsksAgain) {
  const DwellPolicyDef def = region_def();
  EXPECT_FALSE(def.skip_if_picker_en_route);
  Scene scene;
  scene.eta = Millis{600'000};  // even a slow picker
  EXPECT_EQ(recheck_of(decide(def, scene.snapshot(Millis{200'000}))), def.recheck_interval);
  // The limit still comes first.
  EXPECT_EQ(recheck_of(decide(def, scene.snapshot(Millis{10'000}))), Millis{80'000});
  scene.eta.reset();
  EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(Millis{200'000}))));
}

TEST(EnRoute, WhenAllowedSkipsOnlyIfTheEtaExceedsTheThreshold) {
  DwellPolicyDef def = region_def();
  def.skip_if_picker_en_route = true;
  def.en_route_eta_threshold = Millis{30'000};
  Scene scene;
  for (Millis eta : {Millis{0}, Millis{20'000}, Millis{30'000}}) {
    scene.eta = eta;
    EXPECT_EQ(recheck_of(decide(def, scene.snapshot(def.max_dwell))), def.recheck_interval)
        << eta.count();
  }
  scene.eta = Millis{30'001};
  EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(def.max_dwell))));
  // decide_from_stats applies the same gate.
  const std::vector<RegionStats> stats{{1, 0, 0, 100}, {0, 1, 0, 100}};
  scene.eta = Millis{1'000};
  EXPECT_EQ(recheck_of(decide_from_stats(def, scene.snapshot(def.max_dwell), stats)),
            def.recheck_interval);
}

// ---- the skip limit ----

TEST(SkipLimit, DefaultIsOneSoAnItemIsSkippedAtMostOnce) {
  const DwellPolicyDef def = region_def();
  EXPECT_EQ(def.max_skips_per_item, 1);
  Scene scene;
  EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(Millis{100'000}))));
  scene.items[0].times_skipped = 1;
  EXPECT_EQ(recheck_of(decide(def, scene.snapshot(Millis{100'000}))), std::nullopt);
  // Other items' counts do not matter.
  scene.items[0].times_skipped = 0;
  scene.items[1].times_skipped = 7;
  EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(Millis{100'000}))));
}

// ---- adaptive maximum dwell ----

AdaptiveDwellDef adaptive() {
  AdaptiveDwellDef a;
  a.enabled = true;
  return a;  // 60 s..300 s, cycle 40 s, multiple 2, 60 orders per picker-hour
}

TEST(AdaptiveMaxDwell, HandComputedValues) {
  const AdaptiveDwellDef a = adaptive();
  // W = 40 s * (3 + 1) / 2 = 80 s, no load: limit 2 * 80 = 160 s.
  EXPECT_EQ(adaptive_max_dwell(a, 2, 3, 0), Millis{160'000});
  // Load 30 / (2 * 60) = 0.25: W = 80 / 0.75 = 106.667 s, limit 213.333 s.
  EXPECT_EQ(adaptive_max_dwell(a, 2, 3, 30), Millis{213'333});
  // Many pickers, no queue: 2 * 40 / 8 = 10 s, raised to the 60 s floor.
  EXPECT_EQ(adaptive_max_dwell(a, 8, 0, 0), Millis{60'000});
  // A long queue: clamped to 300 s.
  EXPECT_EQ(adaptive_max_dwell(a, 1, 20, 0), Millis{300'000});
}

TEST(AdaptiveMaxDwell, StaysWithinTheBounds) {
  AdaptiveDwellDef a = adaptive();
  a.min_dwell = Millis{45'000};
  a.max_dwell = Millis{200'000};
  for (int pickers = -1; pickers <= 40; ++pickers) {
    for (int waiting = -2; waiting <= 60; waiting += 3) {
      for (double rate :
           {-5.0, 0.0, 10.0, 500.0, 1e9, std::numeric_limits<double>::infinity(), std::nan("")}) {
        const Millis m = adaptive_max_dwell(a, pickers, waiting, rate);
        EXPECT_GE(m, a.min_dwell);
        EXPECT_LE(m, a.max_dwell);
      }
    }
  }
  EXPECT_EQ(adaptive_max_dwell(a, 0, 5, 100), a.max_dwell);  // nobody to serve
  EXPECT_EQ(adaptive_max_dwell(a, 1, 0, std::nan("")), adaptive_max_dwell(a, 1, 0, 0));
}

TEST(AdaptiveMaxDwell, MorePickersNeverLengthenTheLimit) {
  AdaptiveDwellDef a = adaptive();
  a.min_dwell = Millis{1'000};
  a.max_dwell = Millis{3'600'000};
  int strictly = 0;
  for (int waiting : {0, 1, 5, 30}) {
    for (double rate : {0.0, 50.0, 400.0}) {
      for (int p = 1; p < 60; ++p) {
        const Millis fewer = adaptive_max_dwell(a, p, waiting, rate);
        const Millis more = adaptive_max_dwell(a, p + 1, waiting, rate);
        EXPECT_LE(more, fewer) << p << " pickers, " << waiting << " waiting, " << rate << "/h";
        strictly += more < fewer ? 1 : 0;
      }
    }
  }
  EXPECT_GT(strictly, 0);  // and it does respond
}

TEST(AdaptiveMaxDwell, MoreWaitingRobotsOrMoreOrdersNeverShortenTheLimit) {
  AdaptiveDwellDef a = adaptive();
  a.min_dwell = Millis{1'000};
  a.max_dwell = Millis{3'600'000};
  int strictly_robots = 0, strictly_orders = 0;
  for (int p : {1, 3, 10}) {
    for (int w = 0; w < 40; ++w) {
      const Millis fewer = adaptive_max_dwell(a, p, w, 60);
      const Millis more = adaptive_max_dwell(a, p, w + 1, 60);
      EXPECT_GE(more, fewer);
      strictly_robots += more > fewer ? 1 : 0;
    }
    for (double rate = 0; rate < 2000; rate += 25) {
      const Millis lower = adaptive_max_dwell(a, p, 4, rate);
      const Millis higher = adaptive_max_dwell(a, p, 4, rate + 25);
      EXPECT_GE(higher, lower);
      strictly_orders += higher > lower ? 1 : 0;
    }
  }
  EXPECT_GT(strictly_robots, 0);
  EXPECT_GT(strictly_orders, 0);
}

TEST(AdaptiveMaxDwell, DrivesFirstCheckAndDecideWhenEnabled) {
  DwellPolicyDef def = region_def();
  const SiteLoad load{2, 3, 0};                                            // 160 s, as above
  EXPECT_EQ(first_check(def, ArrivalContext{3, 0, load}), def.max_dwell);  // switch off
  def.adaptive = adaptive();
  EXPECT_EQ(first_check(def, ArrivalContext{3, 0, load}), Millis{160'000});
  EXPECT_EQ(first_check(def, ArrivalContext{3, 0}), def.max_dwell);  // no load known
  EXPECT_EQ(effective_max_dwell(def, load), Millis{160'000});
  Scene scene;
  scene.load = load;
  EXPECT_EQ(recheck_of(decide(def, scene.snapshot(Millis{100'000}))), Millis{60'000});
  EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(Millis{160'000}))));
  // The load changes while the robot waits: the limit follows it.
  scene.load = SiteLoad{8, 0, 0};  // 60 s
  EXPECT_TRUE(std::holds_alternative<SkipTo>(decide(def, scene.snapshot(Millis{100'000}))));
}

// ---- validation of the new fields ----

std::string message_of(const DwellPolicyDef& def) {
  const Status s = validate(def);
  return s.ok() ? std::string("ok") : s.error().message;
}

void expect_starts_with(const std::string& message, const std::string& prefix) {
  EXPECT_EQ(message.rfind(prefix, 0), 0u) << message;
}

TEST(ValidateNewFields, EachBadFieldIsNamedByItsScenarioKey) {
  DwellPolicyDef d;
  d.recheck_interval = Millis{0};
  expect_starts_with(message_of(d), "recheck_interval: expected a duration in 1s..3600s");
  d = {};
  d.recheck_interval = Millis{3'600'001};
  expect_starts_with(message_of(d), "recheck_interval: expected");
  d = {};
  d.en_route_eta_threshold = Millis{-1};
  expect_starts_with(message_of(d), "en_route_eta_threshold: expected a duration in 0s..3600s");
  d = {};
  d.adaptive.min_dwell = Millis{500};
  expect_starts_with(message_of(d), "adaptive.min_dwell: expected");
  d = {};
  d.adaptive.max_dwell = Millis{4'000'000};
  expect_starts_with(message_of(d), "adaptive.max_dwell: expected");
  d = {};
  d.adaptive.min_dwell = Millis{200'000};
  d.adaptive.max_dwell = Millis{100'000};
  EXPECT_EQ(message_of(d),
            "adaptive.max_dwell: expected a duration >= adaptive.min_dwell (200s), got 100s");
  d.adaptive.min_dwell = Millis{500};
  EXPECT_EQ(message_of(d), "adaptive.min_dwell: expected a duration in 1s..3600s, got 0.5s");
  d = {};
  d.adaptive.picker_cycle = Millis{0};
  expect_starts_with(message_of(d), "adaptive.picker_cycle: expected");
  d = {};
  d.adaptive.wait_multiple = 0;
  expect_starts_with(message_of(d), "adaptive.wait_multiple: expected a finite number > 0");
  d.adaptive.wait_multiple = std::nan("");
  expect_starts_with(message_of(d), "adaptive.wait_multiple: expected");
  d = {};
  d.adaptive.picker_capacity_per_hour = -3;
  expect_starts_with(message_of(d), "adaptive.picker_capacity: expected");
  d = {};
  d.region_radius_m = 0;
  expect_starts_with(message_of(d), "radius: expected");
  d = {};
  d.max_dwell = Millis{0};  // as the scenario schema: 1s..1h
  expect_starts_with(message_of(d), "max_dwell: expected a duration in 1s..3600s");
}

TEST(ValidateNewFields, DefaultsAndBoundsAreAccepted) {
  DwellPolicyDef d;
  EXPECT_EQ(message_of(d), "ok");
  d.recheck_interval = Millis{1'000};
  d.en_route_eta_threshold = Millis{0};
  d.adaptive.min_dwell = d.adaptive.max_dwell = Millis{3'600'000};
  d.max_dwell = Millis{1'000};
  EXPECT_EQ(message_of(d), "ok");
}

}  // namespace
}  // namespace fleetpick
