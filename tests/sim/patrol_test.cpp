// Patrol (pickers.patrol, docs/model.md "Patrol"): an idle simulated picker
// walks its beat of aisles look point by look point, end to end and back, at
// walking speed over the grid distances, and the controller is told where it
// is at each look point (PickerSeen), so with visibility awareness it finds
// robots a standing picker would not see. `patrol: off` keeps the outputs of
// before patrol existed (a golden run of visibility.yaml), and the run
// invariants hold with patrol on the shipped visibility scenarios.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/sim/world.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

namespace ctl = fleetpick::controller;
namespace fs = std::filesystem;

const fs::path kSource = FLEETPICK_SOURCE_DIR;

// A small visibility site with no orders of its own: the pickers only patrol.
Scenario patrol_site(int pickers, int aisles) {
  Scenario s = default_scenario();
  s.name = "patrol";
  s.shift = Millis{3'600'000};
  s.layout.generate.aisles = aisles;
  s.layout.generate.bays_per_side = 8;
  s.robots.count = 1;
  s.pickers.count = pickers;
  s.pickers.awareness = PickerAwareness::kVisibility;
  s.pickers.patrol = PatrolMode::kOn;
  return s;
}

struct Look {
  Millis at;
  uint32_t picker;
  uint32_t site;
};

struct Patrolled {
  std::vector<Look> looks;
  // Picker 0's position each second, while the controller has it idle.
  std::vector<Point2> positions;
};

Patrolled patrol_for(const Scenario& s, const SiteModel& site, Millis until) {
  WorldOptions options;
  options.scenario_orders = false;
  auto world = World::create(s, site, options);
  EXPECT_TRUE(world.ok()) << (world.ok() ? "" : world.error().message);
  Patrolled out;
  if (!world) return out;
  (*world)->set_observer([&](Millis at, const ctl::Event* e, const ctl::Command*) {
    if (const auto* seen = e ? std::get_if<ctl::PickerSeen>(e) : nullptr)
      out.looks.push_back(Look{at, seen->picker.value, seen->site.value});
  });
  for (Millis t{0}; t <= until; t += Millis{1000}) {
    EXPECT_TRUE((*world)->advance_to(t).ok());
    EXPECT_EQ((*world)->controller().picker(PickerId{0})->state, ctl::PickerState::kIdle);
    out.positions.push_back((*world)->picker_position(PickerId{0}, t));
  }
  return out;
}

TEST(Patrol, AnIdlePickerWalksItsBeatEndToEndAndBack) {
  Scenario s = patrol_site(1, 3);
  s.pickers.patrol_pause = Millis{2000};
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  const Patrolled run = patrol_for(s, **site, Millis{20 * 60'000});
  // One picker, so one beat: every position along every aisle is a look point.
  std::set<std::pair<int, long>> places;
  for (size_t i = 0; i < (*site)->site_count(); ++i)
    if ((*site)->place(i).aisle > 0)
      places.emplace((*site)->place(i).aisle, std::lround((*site)->place(i).along * 1000));
  const size_t n = places.size();
  ASSERT_EQ(n, 3u * 8u);

  std::vector<Look> looks;
  for (const Look& l : run.looks)
    if (l.at > Millis{0}) looks.push_back(l);  // after the start of the shift
  ASSERT_GT(looks.size(), 3 * n);
  const double speed = s.pickers.speed_mps;
  std::set<std::pair<int, long>> seen;
  for (size_t i = 0; i < looks.size(); ++i) {
    const StopPlace& place = (*site)->place(looks[i].site);
    ASSERT_GT(place.aisle, 0) << "look " << i << " is not in an aisle";
    seen.emplace(place.aisle, std::lround(place.along * 1000));
    if (i == 0) continue;
    // Time goes on: each leg takes the pause, then the walk at walking speed
    // over the grid distance.
    ASSERT_NE(looks[i].site, looks[i - 1].site);
    const double metres = (*site)->distance(looks[i - 1].site, looks[i].site);
    const Millis walk{static_cast<int64_t>(std::ceil(metres / speed * 1000.0 - 1e-9))};
    EXPECT_EQ(looks[i].at - looks[i - 1].at, s.pickers.patrol_pause + walk) << "look " << i;
    // Serpentine: on along its aisle, or into the next aisle at the same end.
    const StopPlace& before = (*site)->place(looks[i - 1].site);
    EXPECT_LE(std::abs(place.aisle - before.aisle), 1) << "look " << i;
    if (place.aisle != before.aisle) {
      EXPECT_LT(std::abs(place.along - before.along), 1e-6) << "look " << i;
    } else {
      EXPECT_LT(std::abs(place.along - before.along), 2.0) << "look " << i << " skips a face";
    }
  }
  EXPECT_EQ(seen, places) << "the beat's every look point is visited";
  // End to end and back: the walk repeats with period 2 (n - 1).
  const size_t period = 2 * (n - 1);
  for (size_t i = period; i < looks.size(); ++i)
    ASSERT_EQ(looks[i].site, looks[i - period].site) << "look " << i;
  // The picker is seen to move while idle, not only to jump between looks.
  std::set<std::pair<long, long>> positions;
  for (const Point2& p : run.positions)
    positions.emplace(std::lround(p.x * 100), std::lround(p.y * 100));
  EXPECT_GT(positions.size(), n);
}

TEST(Patrol, EachPickerKeepsToItsOwnBeat) {
  const Scenario s = patrol_site(3, 3);
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  const Patrolled run = patrol_for(s, **site, Millis{10 * 60'000});
  int looks[3] = {0, 0, 0};
  for (const Look& l : run.looks) {
    ASSERT_LT(l.picker, 3u);
    // Three pickers on three aisles: picker p walks aisle p + 1.
    EXPECT_EQ((*site)->place(l.site).aisle, static_cast<int>(l.picker) + 1) << l.at.count();
    ++looks[l.picker];
  }
  for (int count : looks) EXPECT_GT(count, 50);
}

// One picker who sees only 3 m around it and a supervisor who steps in only
// after 30 min: standing where it last served, it misses robots elsewhere.
Scenario short_sighted(PatrolMode patrol) {
  Scenario s = patrol_site(1, 4);
  s.pickers.patrol = patrol;
  s.pickers.visibility_radius_m = 3;
  s.pickers.visibility_fallback = Millis{30 * 60'000};
  s.robots.count = 2;
  s.shift = Millis{2 * 3'600'000};
  s.orders.stream.profile.clear();
  s.orders.stream.orders_per_hour = 20;
  s.policy.skipping_enabled = false;
  return s;
}

TEST(Patrol, APatrollingPickerFindsRobotsAStandingPickerDoesNotSee) {
  const Scenario standing = short_sighted(PatrolMode::kOff);
  const Scenario walking = short_sighted(PatrolMode::kOn);
  auto site = SiteModel::build(standing, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  auto off = simulate(standing, **site);
  auto on = simulate(walking, **site);
  ASSERT_TRUE(off.ok() && on.ok());
  ASSERT_TRUE(check_invariants(*on).ok()) << check_invariants(*on).error().message;
  const Summary dwell_off = summarize(visit_dwells_s(*off));
  const Summary dwell_on = summarize(visit_dwells_s(*on));
  ASSERT_GT(dwell_off.count, 5u);
  ASSERT_GT(dwell_on.count, 5u);
  // Standing still, robots out of sight wait for the supervisor.
  EXPECT_GE(dwell_off.max, 30 * 60 - 1);
  // Walking the beat (about 2 min end to end), the picker finds them.
  EXPECT_LT(dwell_on.max, 10 * 60);
  EXPECT_LT(dwell_on.mean, dwell_off.mean / 3);
  EXPECT_GT(on->units_picked, off->units_picked);
}

std::string read_all(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// tests/sim/golden/visibility-patrol-off holds visibility.yaml's outputs
// from the build before patrol existed (pickers then stood still).
TEST(Patrol, OffGivesTheOutputsOfBeforePatrolByteForByte) {
  auto s = load_scenario_file((kSource / "scenarios/visibility.yaml").string());
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_TRUE(pickers_patrol(s->pickers)) << "auto patrols with visibility awareness";
  s->pickers.patrol = PatrolMode::kOff;
  auto site = SiteModel::build(*s, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  auto result = simulate(*s, **site);
  ASSERT_TRUE(result.ok()) << result.error().message;
  const fs::path golden = kSource / "tests/sim/golden/visibility-patrol-off";
  const std::string summary = summary_json(*s, *result, compute_kpis(*result)).dump(2) + "\n";
  const char* update = std::getenv("FLEETPICK_UPDATE_GOLDEN");
  if (update != nullptr && std::string(update) == "1") {
    // scripts/update-golden: a deliberate model change moves this one too.
    fs::create_directories(golden);
    std::ofstream(golden / "summary.json", std::ios::binary) << summary;
    std::ofstream(golden / "visits.csv", std::ios::binary) << visits_csv(**site, *result);
    GTEST_SKIP() << "updated " << golden.string();
  }
  EXPECT_EQ(summary, read_all(golden / "summary.json"));
  EXPECT_EQ(visits_csv(**site, *result), read_all(golden / "visits.csv"));
  // And patrol on does change them (the comparison can fail).
  s->pickers.patrol = PatrolMode::kOn;
  auto patrolled = simulate(*s, **site);
  ASSERT_TRUE(patrolled.ok());
  EXPECT_NE(visits_csv(**site, *patrolled), read_all(golden / "visits.csv"));
}

class PatrolInvariants : public ::testing::TestWithParam<const char*> {};

TEST_P(PatrolInvariants, HoldWithPatrolOn) {
  auto s = load_scenario_file((kSource / "scenarios" / GetParam()).string());
  ASSERT_TRUE(s.ok()) << s.error().message;
  s->pickers.patrol = PatrolMode::kOn;
  s->output.event_log = true;
  auto site = SiteModel::build(*s, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  for (uint32_t replication : {0u, 1u}) {
    SCOPED_TRACE(replication);
    auto r = simulate(*s, **site, replication);
    ASSERT_TRUE(r.ok()) << r.error().message;
    // Every unit picked at most once, picked + open = ordered, no robot at
    // two stops, no picker serving two robots at once, time never goes back.
    const Status st = check_invariants(*r);
    EXPECT_TRUE(st.ok()) << st.error().message;
    EXPECT_GT(r->lines_picked, 0);
    int64_t looks = 0;
    Millis last{0};
    for (const EventLogEntry& e : r->event_log) {
      EXPECT_GE(e.at, last);
      last = e.at;
      looks += e.event == "patrol_look";
    }
    EXPECT_GT(looks, 0) << "the pickers patrolled";
    // Nobody in two places: a picker's services never overlap.
    std::vector<std::vector<std::pair<Millis, Millis>>> served(static_cast<size_t>(r->pickers));
    for (const VisitRecord& v : r->visits)
      if (v.served) served[static_cast<size_t>(v.picker)].emplace_back(v.dwell_end, v.service_end);
    for (auto& spans : served) {
      std::sort(spans.begin(), spans.end());
      for (size_t i = 1; i < spans.size(); ++i) EXPECT_GE(spans[i].first, spans[i - 1].second);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(VisibilityScenarios, PatrolInvariants,
                         ::testing::Values("visibility.yaml", "patent-premise.yaml"),
                         [](const auto& info) {
                           std::string n = info.param;
                           n = n.substr(0, n.find('.'));
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

}  // namespace
}  // namespace fleetpick::sim
