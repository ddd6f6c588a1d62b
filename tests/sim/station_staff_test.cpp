// Staffed stations (docs/model.md "Staffed stations"): induction.staff /
// packing.staff pickers serve their station and pick between robots. An
// exact case (a staff member away picking serves once its pick is done and
// it has walked back), staff 0 = the run without the keys, fewer staff =
// longer queues at the station, determinism, the staff's books, the
// invariants and state times on every shipped scenario with staff, and the
// refusals.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <string>
#include <vector>

#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/sim/simulator.h"
#include "fleetpick/sim/world.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

using simtest::run_scenario;
using simtest::small_scenario;
using ::testing::HasSubstr;

constexpr auto kStation = static_cast<size_t>(PickerState::kStation);
constexpr auto kPicking = static_cast<size_t>(PickerState::kPicking);

template <typename T>
std::string error_of(const Result<T>& r) {
  return r.ok() ? std::string("<ok>") : r.error().message;
}

// State times add up, the time series to the totals, and each kind's staff
// to its headcount times the horizon.
void expect_books_add_up(const SimResult& r) {
  simtest::expect_state_times_add_up(r);
  for (size_t st = 0; st < static_cast<size_t>(kPickerStates); ++st) {
    const auto& bins = r.series.picker_state_ms[st];
    EXPECT_EQ(std::accumulate(bins.begin(), bins.end(), int64_t{0}), r.picker_state_ms[st]) << st;
  }
  int64_t station_ms = 0;
  for (const StaffStats& staff : r.staff) {
    SCOPED_TRACE(staff.induction ? "induction staff" : "packing staff");
    EXPECT_EQ(std::accumulate(staff.state_ms.begin(), staff.state_ms.end(), int64_t{0}),
              staff.staff * r.horizon.count());
    EXPECT_LE(staff.to_station_ms, staff.state_ms[static_cast<size_t>(PickerState::kWalking)]);
    EXPECT_GE(staff.staff_wait_ms, 0);
    station_ms += staff.state_ms[kStation];
  }
  // Only staff are ever at a station.
  EXPECT_EQ(station_ms, r.picker_state_ms[kStation]);
}

Millis walk_time(double metres, double speed) {
  return Millis{static_cast<int64_t>(std::ceil(metres / speed * 1000.0 - 1e-9))};
}

// Two robots, one picker who is also the induction station's staff: while
// it picks at one robot the other queues at induction, so it is recalled as
// that pick ends, walks back over the site's distance, and inducts the
// waiting robot on arrival.
TEST(StationStaff, AStaffMemberAwayPickingServesAfterItsPickAndTheWalkBack) {
  Scenario s = small_scenario();
  s.shift = Millis{3'600'000};
  s.robots.count = 2;
  s.pickers.count = 1;
  s.induction.staff = 1;
  s.induction.lanes = 1;
  s.output.event_log = true;
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_books_add_up(r);
  const uint32_t station = static_cast<uint32_t>(run.site->induction_site());
  const auto& log = r.event_log;
  int exact = 0;
  for (size_t i = 0; i < log.size(); ++i) {
    if (log[i].event != "staff_recall") continue;
    // Recalled as a pick ended: the service_done logged at that instant.
    const auto done = std::find_if(
        log.begin(), log.begin() + static_cast<std::ptrdiff_t>(i), [&](const EventLogEntry& e) {
          return e.event == "service_done" && e.picker == 0 && e.at == log[i].at;
        });
    if (done == log.begin() + static_cast<std::ptrdiff_t>(i)) continue;
    const Millis expected_arrival =
        log[i].at + walk_time(run.site->distance(static_cast<size_t>(done->site), station),
                              s.pickers.speed_mps);
    const auto arrive =
        std::find_if(log.begin() + static_cast<std::ptrdiff_t>(i), log.end(),
                     [](const EventLogEntry& e) { return e.event == "staff_arrive"; });
    if (arrive == log.end() || arrive->at >= r.horizon) continue;  // the shift ended first
    EXPECT_EQ(arrive->at, expected_arrival);
    EXPECT_EQ(arrive->site, station);
    // The robot that waited for it is inducted by it the moment it is back.
    const auto start = std::find_if(
        arrive, log.end(), [](const EventLogEntry& e) { return e.event == "induction_start"; });
    ASSERT_NE(start, log.end());
    EXPECT_EQ(start->at, expected_arrival);
    EXPECT_EQ(start->picker, 0);
    ++exact;
  }
  EXPECT_GT(exact, 0) << "no recall at the end of a pick";
  ASSERT_EQ(r.staff.size(), 1u);
  EXPECT_TRUE(r.staff[0].induction);
  EXPECT_EQ(r.staff[0].staff, 1);
  EXPECT_GT(r.staff[0].recalls, 0);
  EXPECT_GT(r.staff[0].state_ms[kStation], 0);
  EXPECT_GT(r.staff[0].state_ms[kPicking], 0);
  EXPECT_GT(r.staff[0].staff_wait_ms, 0);
}

TEST(StationStaff, ZeroStaffIsTheRunWithoutTheKeys) {
  const Scenario plain = small_scenario();
  auto zero = apply_scenario_yaml(plain, "induction:\n  staff: 0\npacking:\n  staff: 0\n", "t");
  ASSERT_TRUE(zero.ok()) << error_of(zero);
  const auto a = run_scenario(plain);
  const auto b = run_scenario(*zero);
  simtest::expect_same_run_files(plain, a, *zero, b);
  // Without staff the outputs list neither the state nor the section.
  EXPECT_TRUE(a.result.staff.empty());
  EXPECT_EQ(a.result.picker_state_ms[kStation], 0);
  const auto j = summary_json(plain, a.result, compute_kpis(a.result));
  EXPECT_FALSE(j.contains("staff"));
  EXPECT_FALSE(j["picker_time"].contains("station"));
  EXPECT_EQ(timeseries_csv(a.result).find("picker_station"), std::string::npos);
  // With staff they do.
  Scenario staffed = plain;
  staffed.packing.staff = 1;
  const auto c = run_scenario(staffed);
  ASSERT_TRUE(c.site);
  const auto jc = summary_json(staffed, c.result, compute_kpis(c.result));
  ASSERT_TRUE(jc.contains("staff"));
  ASSERT_EQ(jc["staff"].size(), 1u);
  EXPECT_EQ(jc["staff"][0]["kind"], "packing");
  EXPECT_GT(jc["staff"][0]["serving_share"].get<double>(), 0.0);
  EXPECT_TRUE(jc["picker_time"].contains("station"));
  EXPECT_NE(timeseries_csv(c.result).find("picker_station"), std::string::npos);
  EXPECT_NE(summary_table(staffed, c.result, compute_kpis(c.result)).find("Staff (packing)"),
            std::string::npos);
  ASSERT_TRUE(a.site);
  EXPECT_NE(run_files(plain, *a.site, a.result)[0].content,
            run_files(staffed, *c.site, c.result)[0].content);
}

// A slow packing station with four lanes: one staff member serves one robot
// at a time, three serve three.
TEST(StationStaff, FewerStaffQueueRobotsLongerAtTheStation) {
  auto packing_wait_s = [](int staff) {
    Scenario s = small_scenario();
    s.robots.count = 12;
    s.pickers.count = 6;
    s.orders.stream.orders_per_hour = 400;
    s.packing.lanes = 4;
    s.packing.time_s = Fixed{60};
    s.packing.staff = staff;
    const auto run = run_scenario(s);
    EXPECT_TRUE(run.site);
    expect_books_add_up(run.result);
    const StationStats& packing = run.result.stations.back();
    EXPECT_FALSE(packing.induction);
    EXPECT_GT(packing.served, 0);
    struct Out {
      double wait_s, staff_wait_s;
      double packed;
    } out{static_cast<double>(packing.wait_ms) / 1000.0 / static_cast<double>(packing.served),
          run.result.staff.empty() ? 0.0
                                   : static_cast<double>(run.result.staff[0].staff_wait_ms) /
                                         1000.0 / static_cast<double>(run.result.staff[0].taken),
          static_cast<double>(packing.served)};
    return out;
  };
  const auto none = packing_wait_s(0), one = packing_wait_s(1), three = packing_wait_s(3);
  EXPECT_GT(one.wait_s, three.wait_s);
  EXPECT_GT(one.wait_s, none.wait_s);
  EXPECT_GT(one.staff_wait_s, three.staff_wait_s);
  EXPECT_GT(one.staff_wait_s, 0.0);
  EXPECT_EQ(none.staff_wait_s, 0.0);
}

TEST(StationStaff, ARunIsDeterministic) {
  Scenario s = small_scenario();
  s.induction.staff = 1;
  s.packing.staff = 1;
  s.output.event_log = true;
  const auto a = run_scenario(s);
  const auto b = run_scenario(s);
  simtest::expect_same_run_files(s, a, s, b);
}

// A shipped scenario's first hour with one staff member per station of each
// kind, and enough pickers for them.
Result<Scenario> staffed_hour_of(const std::filesystem::path& file) {
  auto s = load_scenario_file(file.string());
  if (!s) return s;
  s->shift = std::min(s->shift, Millis{3'600'000});
  s->induction.staff = 1;
  s->packing.staff = 1;
  s->pickers.count = std::max(s->pickers.count, 8);
  return s;
}

// Every shipped scenario's staffed hour: the invariants hold, the state
// times and the staff's books add up, and the staff both serve and pick.
TEST(StationStaff, InvariantsHoldOnEveryShippedScenarioWithStaff) {
  int checked = 0;
  for (const std::filesystem::path& file : simtest::shipped_scenario_files()) {
    SCOPED_TRACE(file.string());
    auto s = staffed_hour_of(file);
    ASSERT_TRUE(s.ok()) << s.error().message;
    s->warm_up = std::min(s->warm_up, Millis{600'000});
    const auto run = run_scenario(*s);
    ASSERT_TRUE(run.site);
    const SimResult& r = run.result;
    expect_books_add_up(r);
    EXPECT_GT(r.lines_picked, 0);
    ASSERT_EQ(r.staff.size(), 2u);
    for (const StaffStats& staff : r.staff) {
      SCOPED_TRACE(staff.induction ? "induction" : "packing");
      EXPECT_GT(staff.state_ms[kStation], 0);
      EXPECT_GT(staff.taken, 0);
    }
    ++checked;
  }
  EXPECT_GE(checked, 6);
}

// A staff member recalled as its pick ends logs out with that stop: the
// controller sends it to no other robot first (a dispatch undone at the same
// instant, a walk never made). Every shipped scenario, an hour, staff at both
// kinds of station, so recalls at the end of a pick happen.
TEST(StationStaff, ARecalledStaffMemberIsSentToNoRobotOnTheWay) {
  int recalls_after_a_pick = 0;
  for (const std::filesystem::path& file : simtest::shipped_scenario_files()) {
    SCOPED_TRACE(file.string());
    auto s = staffed_hour_of(file);
    ASSERT_TRUE(s.ok()) << s.error().message;
    s->output.event_log = true;
    const auto run = run_scenario(*s);
    ASSERT_TRUE(run.site);
    const auto& log = run.result.event_log;
    for (size_t i = 0; i < log.size(); ++i) {
      if (log[i].event != "staff_recall") continue;
      // The picker's entries at this instant before the recall.
      bool after_pick = false;
      for (size_t j = i; j-- > 0 && log[j].at == log[i].at;) {
        if (log[j].picker != log[i].picker) continue;
        EXPECT_NE(log[j].event, "picker_dispatch")
            << "picker " << log[i].picker << " dispatched and recalled at t=" << log[i].at.count();
        after_pick = after_pick || log[j].event == "service_done";
      }
      recalls_after_a_pick += after_pick ? 1 : 0;
    }
  }
  EXPECT_GT(recalls_after_a_pick, 0);
}

// World::picker_station_duty is the live server's only way to tell staff at
// a station from pickers off shift, so it must agree with the controller at
// every step: on duty exactly while the controller has the picker logged
// out, serving only once there, and never for an ordinary picker.
TEST(StationStaff, StationDutyAgreesWithTheControllerAtEveryStep) {
  Scenario s = small_scenario();
  s.shift = Millis{2 * 3'600'000};
  s.robots.count = 6;
  s.pickers.count = 4;
  s.induction.staff = 1;
  s.packing.staff = 1;
  auto site = SiteModel::build(s, 1);
  ASSERT_TRUE(site.ok()) << error_of(site);
  auto created = World::create(s, **site, WorldOptions{});
  ASSERT_TRUE(created.ok()) << error_of(created);
  World& world = **created;
  const std::string induction = (**site).induction_names().at(0);
  const std::string packing = (**site).packing_names().at(0);
  // Pickers 0 and 1 are the staff (induction first), 2 and 3 pick only.
  std::vector<int> walking(2, 0), there(2, 0), serving(2, 0), picking(2, 0);
  int steps = 0;
  while (const auto next = world.next_event_time()) {
    ASSERT_TRUE(world.advance_to(*next).ok());
    ++steps;
    for (uint32_t p = 0; p < 4; ++p) {
      SCOPED_TRACE(::testing::Message() << "picker " << p << " at " << next->count() << " ms");
      const auto duty = world.picker_station_duty(PickerId{p});
      const auto view = world.controller().picker(PickerId{p});
      ASSERT_TRUE(view);
      EXPECT_EQ(duty.has_value(), view->state == controller::PickerState::kLoggedOut);
      if (p >= 2) {
        EXPECT_FALSE(duty);
        continue;
      }
      if (!duty) {
        picking[p] += view->state == controller::PickerState::kPicking ? 1 : 0;
        continue;
      }
      EXPECT_EQ(duty->station, p == 0 ? induction : packing);
      EXPECT_TRUE(!duty->serving || duty->arrived);
      ++(duty->arrived ? there : walking)[p];
      serving[p] += duty->serving ? 1 : 0;
    }
  }
  EXPECT_GT(steps, 1000);
  for (size_t p = 0; p < 2; ++p) {
    SCOPED_TRACE(::testing::Message() << "staff " << p);
    EXPECT_GT(walking[p], 0);
    EXPECT_GT(there[p], 0);
    EXPECT_GT(serving[p], 0);
    EXPECT_GT(picking[p], 0);
  }
  EXPECT_FALSE(world.picker_station_duty(PickerId{4}));
  ASSERT_TRUE(world.finish().ok());
  EXPECT_FALSE(world.picker_station_duty(PickerId{0}));
}

TEST(StationStaff, BadStaffIsRefusedNamingTheKeys) {
  EXPECT_THAT(error_of(apply_override(default_scenario(), "induction.staff=-1")),
              HasSubstr("induction.staff: expected an integer in 0..1000"));
  EXPECT_THAT(error_of(apply_override(default_scenario(), "packing.staff=two")),
              HasSubstr("packing.staff: expected an integer in 0..1000"));
  // More staff than pickers, judged on the combination.
  EXPECT_THAT(
      error_of(resolve_scenario("", {"pickers.count=2", "induction.staff=2", "packing.staff=1"})),
      HasSubstr("induction.staff, packing.staff: 2 + 1 staff per station are drawn from "
                "pickers.count (2)"));
  EXPECT_TRUE(resolve_scenario("", {"pickers.count=3", "induction.staff=2", "packing.staff=1"}));
  // The layout's stations count: two of each kind need twice the staff.
  Scenario s = small_scenario();
  s.layout.generate.induction_stations = 2;
  s.layout.generate.packing_stations = 2;
  s.layout.generate.station_spacing_m = 5.0;
  s.pickers.count = 3;
  s.induction.staff = 1;
  s.packing.staff = 1;
  ASSERT_TRUE(validate_scenario(s));
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok()) << error_of(site);
  EXPECT_THAT(error_of(simulate(s, **site)),
              HasSubstr("1 per induction station x 2 + 1 per packing station x 2 = 4 staff are "
                        "drawn from pickers.count (3)"));
  // People and a real fleet walk and serve themselves: no staff there.
  s.pickers.count = 4;
  WorldOptions people;
  people.pickers = PickerMode::kExternal;
  EXPECT_THAT(error_of(World::create(s, **site, people)),
              HasSubstr("staffed stations need simulated pickers and robots"));
}

}  // namespace
}  // namespace fleetpick::sim
