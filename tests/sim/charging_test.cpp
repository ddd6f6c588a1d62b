// Charging (docs/model.md "Charging"): robots below the threshold charge
// between order sets at the layout's chargers and book the time as the
// state "charging". Hand-computable charge times, an 8 h shift that shows
// the availability lost, parked robots charging at the exact ms they cross
// critical, levels that stop at 0 %, determinism, the invariants and state
// times on every shipped scenario with charging on, and the outputs
// without it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/sim/simulator.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

using simtest::run_scenario;
using simtest::small_scenario;

constexpr auto kCharging = static_cast<size_t>(RobotState::kCharging);

Scenario charging_scenario() {
  Scenario s = small_scenario();
  s.charging.enabled = true;
  return s;
}

void expect_state_times_add_up(const SimResult& r) {
  simtest::expect_state_times_add_up(r);
  // The time series add up to the totals, the charging state too.
  for (size_t st = 0; st < static_cast<size_t>(kRobotStates); ++st) {
    const auto& bins = r.series.robot_state_ms[st];
    EXPECT_EQ(std::accumulate(bins.begin(), bins.end(), int64_t{0}), r.robot_state_ms[st]);
  }
}

struct LoggedCharge {
  Millis start{0}, done{0};
};

std::vector<LoggedCharge> charges_of(const SimResult& r, int32_t robot) {
  std::vector<LoggedCharge> out;
  for (const EventLogEntry& e : r.event_log) {
    if (e.robot != robot) continue;
    if (e.event == "charge_start") out.push_back(LoggedCharge{e.at, Millis{-1}});
    if (e.event == "charge_done") {
      EXPECT_FALSE(out.empty());
      if (!out.empty()) out.back().done = e.at;
    }
  }
  return out;
}

// No drain: one robot at 20 % charges once, 60 % points at 60 %/h: exactly
// one hour, then never again (it leaves at 80 %, above the threshold).
TEST(Charging, OneRobotWithoutDrainChargesExactlyTheComputedTime) {
  Scenario s = charging_scenario();
  s.robots.count = 1;
  s.shift = Millis{3 * 3'600'000};
  s.output.event_log = true;
  s.charging.drain_per_km = 0;
  s.charging.drain_per_hour = 0;
  s.charging.initial = 20;
  s.charging.threshold = 30;
  s.charging.leave_at = 80;
  s.charging.rate_per_hour = 60;
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_state_times_add_up(r);
  ASSERT_TRUE(r.charging);
  EXPECT_EQ(r.charging->charges, 1);
  EXPECT_EQ(r.charging->queue_ms, 0);
  EXPECT_DOUBLE_EQ(r.charging->lowest_level, 20.0);
  EXPECT_EQ(r.robot_state_ms[kCharging], 3'600'000);
  const auto logged = charges_of(r, 0);
  ASSERT_EQ(logged.size(), 1u);
  EXPECT_EQ((logged[0].done - logged[0].start).count(), 3'600'000);
  // It went on working after the charge.
  int64_t visits_after = 0;
  for (const VisitRecord& v : r.visits) visits_after += v.arrival > logged[0].done ? 1 : 0;
  EXPECT_GT(visits_after, 0);
}

// Drain per hour only: the level at the charge's start is initial - drain x
// hours elapsed, and the charge lasts ceil((leave_at - level) / rate) ms.
TEST(Charging, HourlyDrainGivesTheLevelAndTheChargeTime) {
  Scenario s = charging_scenario();
  s.robots.count = 1;
  s.shift = Millis{3 * 3'600'000};
  s.output.event_log = true;
  s.charging.drain_per_km = 0;
  s.charging.drain_per_hour = 10;
  s.charging.initial = 33;
  s.charging.threshold = 30;
  s.charging.leave_at = 90;
  s.charging.rate_per_hour = 45;
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_state_times_add_up(r);
  const auto logged = charges_of(r, 0);
  ASSERT_GE(logged.size(), 1u);
  const double hours = static_cast<double>(logged[0].start.count()) / 3'600'000.0;
  const double level = 33.0 - 10.0 * hours;
  EXPECT_LT(level, 30.0);
  EXPECT_NEAR(r.charging->lowest_level, level, 1e-9);
  const auto expected = static_cast<int64_t>(std::ceil((90.0 - level) / 45.0 * 3'600'000.0 - 1e-9));
  ASSERT_GE(logged[0].done.count(), 0);
  EXPECT_EQ((logged[0].done - logged[0].start).count(), expected);
}

// Two robots at one charger, both below the threshold from the start and
// without drain: each charge takes exactly 1 h (10 % to 80 % at 70 %/h).
Scenario two_robots_one_charger(Millis shift) {
  Scenario s = charging_scenario();
  s.robots.count = 2;
  s.shift = shift;
  s.layout.generate.chargers = 1;
  s.output.event_log = true;
  s.charging.drain_per_km = 0;
  s.charging.drain_per_hour = 0;
  s.charging.initial = 10;
  s.charging.threshold = 30;
  s.charging.leave_at = 80;
  s.charging.rate_per_hour = 70;
  return s;
}

// Both empty at once: the second queues for the first's whole charge.
TEST(Charging, OneChargerIsAQueue) {
  const auto run = run_scenario(two_robots_one_charger(Millis{4 * 3'600'000}));
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_state_times_add_up(r);
  ASSERT_TRUE(r.charging);
  EXPECT_EQ(r.charging->chargers, 1);
  EXPECT_EQ(r.charging->charges, 2);
  const auto a = charges_of(r, 0), b = charges_of(r, 1);
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);
  // One at a time, and whoever waited waited for the whole other charge.
  const LoggedCharge& first = a[0].start < b[0].start ? a[0] : b[0];
  const LoggedCharge& second = a[0].start < b[0].start ? b[0] : a[0];
  EXPECT_GE(second.start, first.done);
  EXPECT_GT(r.charging->queue_ms, 0);
  EXPECT_EQ(r.robot_state_ms[kCharging], 2 * 3'600'000 + r.charging->queue_ms);
}

// The shift ends while the second robot still waits for the one charger:
// its wait shows as still queued (count, and its wait so far from its
// arrival in the event log), not as a charger nobody waited for.
TEST(Charging, ARobotStillQueuedAtTheEndIsCountedWithItsWaitSoFar) {
  const Scenario s = two_robots_one_charger(Millis{45 * 60'000});  // less than one charge
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  ASSERT_TRUE(r.charging);
  EXPECT_EQ(r.charging->charges, 1);
  std::vector<Millis> arrivals;
  int32_t charging_robot = -1;
  for (const EventLogEntry& e : r.event_log) {
    if (e.event == "charger_arrive") arrivals.push_back(e.at);
    if (e.event == "charge_start") charging_robot = e.robot;
  }
  ASSERT_EQ(arrivals.size(), 2u);
  ASSERT_GE(charging_robot, 0);
  Millis waiting_since{-1};
  for (const EventLogEntry& e : r.event_log)
    if (e.event == "charger_arrive" && e.robot != charging_robot) waiting_since = e.at;
  ASSERT_GE(waiting_since, Millis{0});
  EXPECT_EQ(r.charging->queued_at_end, 1);
  EXPECT_EQ(r.charging->queued_at_end_wait_ms, (r.horizon - waiting_since).count());
  const auto j = summary_json(s, r, compute_kpis(r));
  EXPECT_EQ(j["charging"]["robots_queued_at_end"], 1);
  EXPECT_DOUBLE_EQ(j["charging"]["queued_at_end_wait_mean_s"].get<double>(),
                   to_seconds(r.horizon - waiting_since));
  EXPECT_NE(summary_table(s, r, compute_kpis(r)).find("; 1 still queued at the end"),
            std::string::npos);
}

// Below critical on arriving at its first stop (at critical when parked, so
// the idle check leaves it be; the drive there takes it below): the robot
// leaves service before it dwells (its orders go back to the queue),
// charges, comes back, and every order is still picked once.
TEST(Charging, BelowCriticalARobotLeavesServiceChargesAndComesBack) {
  Scenario s = charging_scenario();
  s.robots.count = 1;
  s.shift = Millis{3 * 3'600'000};
  s.output.event_log = true;
  s.charging.drain_per_km = 0.01;
  s.charging.drain_per_hour = 0;
  s.charging.threshold = 30;
  s.charging.critical = 15;
  s.charging.initial = 15;
  s.charging.leave_at = 80;
  s.charging.rate_per_hour = 66;
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_state_times_add_up(r);
  int out = 0, dwells_before_charge = 0;
  const auto logged = charges_of(r, 0);
  ASSERT_EQ(logged.size(), 1u);
  int64_t stop = -1, charger = -1;
  for (const EventLogEntry& e : r.event_log) {
    if (e.robot != 0) continue;
    out += e.event == "out_of_service" ? 1 : 0;
    if (e.event == "out_of_service" && stop < 0) stop = e.site;
    if (e.event == "to_charger" && charger < 0) charger = e.site;
    if (e.event == "arrive_stop" && e.at < logged[0].start) ++dwells_before_charge;
  }
  EXPECT_EQ(out, 1);
  EXPECT_EQ(dwells_before_charge, 0);
  ASSERT_GE(stop, 0);
  ASSERT_GE(charger, 0);
  EXPECT_GT(run.site->place(static_cast<size_t>(stop)).aisle, 0);  // a pick face
  // Its level at the charger: 15 % less the drives from induction to the
  // stop and on to the charger.
  double level = s.charging.initial;
  level -= run.site->distance(run.site->induction_site(), static_cast<size_t>(stop)) / 1000.0 *
           s.charging.drain_per_km;
  level -= run.site->distance(static_cast<size_t>(stop), static_cast<size_t>(charger)) / 1000.0 *
           s.charging.drain_per_km;
  EXPECT_LT(level, s.charging.critical);
  EXPECT_DOUBLE_EQ(r.charging->lowest_level, level);
  const auto expected = static_cast<int64_t>(
      std::ceil((s.charging.leave_at - level) / s.charging.rate_per_hour * 3'600'000.0 - 1e-9));
  EXPECT_EQ((logged[0].done - logged[0].start).count(), expected);
  // Robot 0 works again after the charge.
  int64_t visits_after = 0;
  for (const VisitRecord& v : r.visits) visits_after += v.arrival > logged[0].done ? 1 : 0;
  EXPECT_GT(visits_after, 0);
  EXPECT_GT(r.lines_picked, 0);
}

// An 8 h shift with low batteries: robots charge, and the fleet loses
// availability (idle robot time) against the same shift without charging.
TEST(Charging, AnEightHourShiftShowsRobotsChargingAndTheAvailabilityLost) {
  Scenario off = small_scenario();
  off.shift = Millis{8 * 3'600'000};
  off.orders.saturation = true;
  Scenario on = off;
  on.charging.enabled = true;
  on.charging.initial = 60;
  on.charging.initial_spread = 30;
  const auto a = run_scenario(off);
  const auto b = run_scenario(on);
  ASSERT_TRUE(a.site && b.site);
  expect_state_times_add_up(b.result);
  const SimResult& r = b.result;
  ASSERT_TRUE(r.charging);
  EXPECT_FALSE(a.result.charging);
  EXPECT_GT(r.charging->charges, 0);
  const auto j = summary_json(on, r, compute_kpis(r));
  ASSERT_TRUE(j.contains("charging"));
  EXPECT_GT(j["charging"]["charge_time_share"].get<double>(), 0.0);
  EXPECT_GT(j["charging"]["robots_unavailable_mean"].get<double>(), 0.0);
  EXPECT_EQ(j["charging"]["charges"], r.charging->charges);
  EXPECT_GT(j["robot_time"]["charging"].get<double>(), 0.0);
  // Nobody charges without it, and the robots working or waiting for work
  // have less time with it.
  EXPECT_EQ(a.result.robot_state_ms[kCharging], 0);
  const auto idle = static_cast<size_t>(RobotState::kIdle);
  EXPECT_LT(r.robot_state_ms[idle] + r.robot_state_ms[static_cast<size_t>(RobotState::kDriving)] +
                r.robot_state_ms[static_cast<size_t>(RobotState::kDwelling)],
            a.result.robot_state_ms[idle] +
                a.result.robot_state_ms[static_cast<size_t>(RobotState::kDriving)] +
                a.result.robot_state_ms[static_cast<size_t>(RobotState::kDwelling)]);
  EXPECT_LE(r.lines_picked, a.result.lines_picked);
  // The table and the time series name the state.
  EXPECT_NE(summary_table(on, r, compute_kpis(r)).find("Charging"), std::string::npos);
  EXPECT_NE(timeseries_csv(r).find("robot_charging"), std::string::npos);
}

// The level the world books for a robot idle since `since` at `level`:
// the same expression as its hourly drain.
double idle_level(double level, double drain_per_hour, Millis since, Millis at) {
  return level - drain_per_hour * static_cast<double>((at - since).count()) / 3'600'000.0;
}

std::vector<Millis> times_of(const SimResult& r, int32_t robot, const std::string& event) {
  std::vector<Millis> out;
  for (const EventLogEntry& e : r.event_log)
    if (e.robot == robot && e.event == event) out.push_back(e.at);
  return out;
}

// No orders for 5 h: parked robots drain by the hour and none of them gets
// an order to drive for. Each leaves service at the first tick its level is
// below critical, charges, and no level goes below 0 (before the idle
// check they sat parked down to -10 % and only noticed at their first stop).
TEST(Charging, AnIdleRobotChargesAtTheTickItCrossesCritical) {
  Scenario s = charging_scenario();
  s.robots.count = 3;
  s.shift = Millis{6 * 3'600'000};
  s.layout.generate.chargers = 3;
  s.output.event_log = true;
  s.orders.stream.orders_per_hour = 30;
  s.orders.stream.profile = {RatePiece{Millis{0}, 0.0}, RatePiece{Millis{5 * 3'600'000}, 1.0}};
  s.charging.drain_per_km = 0;
  s.charging.drain_per_hour = 10;
  s.charging.initial = 40;
  s.charging.initial_spread = 4;  // 40, 38, 36 %
  s.charging.threshold = 30;
  s.charging.critical = 15;
  s.charging.leave_at = 90;
  s.charging.rate_per_hour = 60;
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_state_times_add_up(r);
  ASSERT_TRUE(r.charging);
  EXPECT_GE(r.charging->lowest_level, 0.0);
  EXPECT_LT(r.charging->lowest_level, s.charging.critical);
  EXPECT_EQ(r.charging->charges, 3);
  for (int32_t robot = 0; robot < 3; ++robot) {
    SCOPED_TRACE(robot);
    const double initial = s.charging.initial - 2.0 * robot;
    const auto out = times_of(r, robot, "out_of_service");
    ASSERT_EQ(out.size(), 1u);
    // The first tick below critical: not one tick earlier.
    const Millis t = out[0];
    EXPECT_LT(idle_level(initial, s.charging.drain_per_hour, Millis{0}, t), s.charging.critical);
    EXPECT_GE(idle_level(initial, s.charging.drain_per_hour, Millis{0}, t - Millis{1}),
              s.charging.critical);
    ASSERT_EQ(times_of(r, robot, "to_charger").size(), 1u);
    EXPECT_EQ(times_of(r, robot, "to_charger")[0], t);
    EXPECT_TRUE(times_of(r, robot, "arrive_stop").empty() ||
                times_of(r, robot, "arrive_stop")[0] > t);
    ASSERT_EQ(charges_of(r, robot).size(), 1u);
  }
  // Orders came in the last hour and were picked.
  EXPECT_GT(r.lines_picked, 0);
}

// Robots that always have work (a backlog) are never taken out by the idle
// check armed while they were parked: they leave service only at a stop
// (or charge by the threshold rule between order sets).
TEST(Charging, ARobotWithWorkIsCheckedAtItsStopsNotWhileParked) {
  Scenario s = charging_scenario();
  s.shift = Millis{4 * 3'600'000};
  s.output.event_log = true;
  s.orders.saturation = true;
  s.charging.drain_per_hour = 10;
  s.charging.initial = 40;
  s.charging.initial_spread = 30;
  s.charging.threshold = 15;
  s.charging.critical = 15;
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_state_times_add_up(r);
  ASSERT_TRUE(r.charging);
  EXPECT_GE(r.charging->lowest_level, 0.0);
  EXPECT_GT(r.charging->charges, 0);
  int out = 0;
  for (const EventLogEntry& e : r.event_log) {
    if (e.event != "out_of_service") continue;
    ++out;
    EXPECT_GT(run.site->place(static_cast<size_t>(e.site)).aisle, 0) << "robot " << e.robot;
  }
  EXPECT_GT(out, 0);
}

// Few orders, long idle spells between them: robots are parked, woken and
// parked again, and whichever way they leave service they go to a charger
// at that tick; no level goes below 0.
TEST(Charging, FewOrdersLongIdleSpellsKeepTheLevelAboveZero) {
  Scenario s = charging_scenario();
  s.shift = Millis{6 * 3'600'000};
  s.output.event_log = true;
  s.orders.stream.orders_per_hour = 20;
  s.charging.drain_per_hour = 12;
  s.charging.initial = 60;
  s.charging.initial_spread = 50;
  s.charging.critical = 15;
  s.layout.generate.chargers = 1;
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_state_times_add_up(r);
  ASSERT_TRUE(r.charging);
  EXPECT_GE(r.charging->lowest_level, 0.0);
  EXPECT_GT(r.charging->charges, 0);
  EXPECT_GT(r.lines_picked, 0);
  int parked_out = 0;
  for (int32_t robot = 0; robot < s.robots.count; ++robot) {
    const auto to_charger = times_of(r, robot, "to_charger");
    for (const EventLogEntry& e : r.event_log) {
      if (e.robot != robot || e.event != "out_of_service") continue;
      EXPECT_TRUE(std::find(to_charger.begin(), to_charger.end(), e.at) != to_charger.end())
          << "robot " << robot << " at " << e.at.count();
      parked_out += run.site->place(static_cast<size_t>(e.site)).aisle == 0 ? 1 : 0;
    }
  }
  EXPECT_GT(parked_out, 0);  // some left service parked, between orders
}

// One charger, two robots crossing critical together, a charge that
// outlasts the shift: the second one queues and drains to empty, and the
// level booked stops at 0 % (it is booked at the end of the shift too).
TEST(Charging, AQueuedRobotsLevelStopsAtZero) {
  Scenario s = charging_scenario();
  s.robots.count = 2;
  s.shift = Millis{5 * 3'600'000};
  s.layout.generate.chargers = 1;
  s.output.event_log = true;
  s.orders.stream.profile = {RatePiece{Millis{0}, 0.0}};
  s.charging.drain_per_km = 0;
  s.charging.drain_per_hour = 10;
  s.charging.initial = 20;
  s.charging.threshold = 30;
  s.charging.critical = 15;
  s.charging.leave_at = 90;
  s.charging.rate_per_hour = 5;  // 15 h per charge
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_state_times_add_up(r);
  ASSERT_TRUE(r.charging);
  EXPECT_EQ(r.charging->charges, 1);
  // 15 % at 0.5 h, queued from then: empty 1.5 h later, inside the shift.
  EXPECT_EQ(r.charging->lowest_level, 0.0);
}

// A drive longer than the battery: the level is booked at 0 %, not below,
// and the robot leaves service at the stop it reaches.
TEST(Charging, ADriveBookedPastEmptyStopsAtZero) {
  Scenario s = charging_scenario();
  s.robots.count = 1;
  s.shift = Millis{2 * 3'600'000};
  s.output.event_log = true;
  s.charging.drain_per_hour = 0;
  s.charging.drain_per_km = 2000;  // 2 % per metre
  s.charging.initial = 40;
  s.charging.critical = 15;
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  const SimResult& r = run.result;
  expect_state_times_add_up(r);
  ASSERT_TRUE(r.charging);
  EXPECT_EQ(r.charging->lowest_level, 0.0);
  EXPECT_GE(times_of(r, 0, "out_of_service").size(), 1u);
  EXPECT_GT(r.charging->charges, 0);
}

// The energy balance (output.h): without a drain per km, the fleet drains
// exactly robots x drain_per_hour over the window while no robot is on a
// charger (100 % at 8 %/h stays above the threshold for 8.75 h).
// A charging run of small_scenario with these drains, in which no robot
// charges, with its energy balance.
struct Balanced {
  Scenario scenario;
  SimResult result;
  EnergyBalance balance;
};
std::optional<Balanced> run_without_charges(double per_hour, double per_km, Millis warm_up,
                                            Millis shift) {
  Scenario s = charging_scenario();
  s.shift = shift;
  s.warm_up = warm_up;
  s.charging.drain_per_hour = per_hour;
  s.charging.drain_per_km = per_km;
  auto run = run_scenario(s);
  EXPECT_TRUE(run.site);
  if (!run.site) return std::nullopt;
  EXPECT_EQ(run.result.charging->charges, 0);
  const auto balance = energy_balance(run.result);
  EXPECT_TRUE(balance);
  if (!balance) return std::nullopt;
  return Balanced{s, std::move(run.result), *balance};
}

TEST(Charging, TheHourlyDrainOfTheFleetIsBookedExactly) {
  const auto run = run_without_charges(8, 0, Millis{3'600'000}, Millis{4 * 3'600'000});
  ASSERT_TRUE(run);
  const Scenario& s = run->scenario;
  const SimResult& r = run->result;
  const EnergyBalance* balance = &run->balance;
  const int chargers = r.charging->chargers;
  EXPECT_NEAR(balance->drain_per_hour, 8.0 * r.robots, 1e-6);
  // Had every charger been busy, those robots would not have drained.
  EXPECT_NEAR(balance->drain_with_every_charger_busy, 8.0 * (r.robots - chargers), 1e-6);
  EXPECT_EQ(balance->supply_per_hour, chargers * s.charging.rate_per_hour);
}

// Without an hourly drain, the drain is the distance driven in the window
// times drain_per_km (booked as each drive starts, as the distance is).
TEST(Charging, TheDrainPerKmIsTheDistanceDriven) {
  const auto run = run_without_charges(0, 2, Millis{1'800'000}, small_scenario().shift);
  ASSERT_TRUE(run);
  const Scenario& s = run->scenario;
  const SimResult& r = run->result;
  const EnergyBalance* balance = &run->balance;
  const double km = (r.robot_distance_m - r.at_warm_up.robot_distance_m) / 1000.0;
  ASSERT_GT(km, 1.0);
  const double hours = to_seconds(r.horizon - s.warm_up) / 3600.0;
  EXPECT_NEAR(balance->drain_per_hour, 2.0 * km / hours, 1e-6);
  EXPECT_NEAR(balance->drain_with_every_charger_busy, balance->drain_per_hour, 1e-9);
}

// One run from full batteries hides a charger bank that cannot keep up;
// the summary says so, and says nothing where the chargers have room.
TEST(Charging, TheSummaryWarnsWhenTheChargersCannotKeepTheFleetCharged) {
  Scenario s = charging_scenario();
  s.layout.generate.chargers = 1;
  s.charging.drain_per_hour = 20;  // 10 robots: 180 %/h with the charger busy
  s.charging.rate_per_hour = 60;
  const auto starved = run_scenario(s);
  ASSERT_TRUE(starved.site);
  const auto balance = energy_balance(starved.result);
  ASSERT_TRUE(balance);
  EXPECT_FALSE(balance->lasts());
  const std::string table = summary_table(s, starved.result, compute_kpis(starved.result));
  EXPECT_NE(table.find("warning: the chargers cannot keep the fleet charged"), std::string::npos)
      << table;
  EXPECT_EQ(summary_json(s, starved.result, compute_kpis(starved.result))["charging"]["lasts"],
            false);
  // The KPI sweeps and `size` read: the same load, above 1.
  EXPECT_DOUBLE_EQ(compute_kpis(starved.result).get("charger_load"), balance->charger_load());
  EXPECT_GT(compute_kpis(starved.result).get("charger_load"), 1.0);

  s.layout.generate.chargers = 4;
  s.charging.drain_per_hour = 2;  // 10 robots: at most 20 %/h by the hour, against 240 %/h
  const auto roomy = run_scenario(s);
  ASSERT_TRUE(roomy.site);
  ASSERT_TRUE(energy_balance(roomy.result)->lasts());
  EXPECT_LT(energy_balance(roomy.result)->charger_load(), kChargersNearTheirLimit);
  EXPECT_DOUBLE_EQ(compute_kpis(roomy.result).get("charger_load"),
                   energy_balance(roomy.result)->charger_load());
  EXPECT_GT(compute_kpis(roomy.result).get("charger_load"), 0.0);
  s.charging.enabled = false;
  const auto uncharged = run_scenario(s);
  EXPECT_FALSE(energy_balance(uncharged.result));
  EXPECT_EQ(compute_kpis(uncharged.result).get("charger_load"), 0.0) << "no chargers, no load";
  const std::string fine = summary_table(s, roomy.result, compute_kpis(roomy.result));
  EXPECT_EQ(fine.find("warning: the chargers"), std::string::npos) << fine;
  EXPECT_NE(fine.find("Battery balance"), std::string::npos) << fine;
}

TEST(Charging, OffWritesNoChargingOutputs) {
  const Scenario s = small_scenario();
  const auto run = run_scenario(s);
  ASSERT_TRUE(run.site);
  EXPECT_FALSE(run.result.charging);
  EXPECT_EQ(run.result.robot_state_ms[kCharging], 0);
  const auto j = summary_json(s, run.result, compute_kpis(run.result));
  EXPECT_FALSE(j.contains("charging"));
  EXPECT_FALSE(j["robot_time"].contains("charging"));
  EXPECT_EQ(timeseries_csv(run.result).find("charging"), std::string::npos);
}

TEST(Charging, ARunIsDeterministic) {
  Scenario s = charging_scenario();
  s.charging.initial = 35;
  s.charging.initial_spread = 10;
  s.layout.generate.chargers = 2;
  const auto a = run_scenario(s);
  const auto b = run_scenario(s);
  ASSERT_TRUE(a.site && b.site);
  ASSERT_TRUE(a.result.charging);
  EXPECT_GT(a.result.charging->charges, 0);
  simtest::expect_same_run_files(s, a, s, b);
}

TEST(Charging, KeysAreCheckedAndALayoutWithoutChargersIsAnError) {
  const auto bad = apply_scenario_yaml(default_scenario(), "charging:\n  threshold: 150\n", "t");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("charging.threshold"), std::string::npos);
  const auto ok =
      apply_scenario_yaml(default_scenario(), "charging:\n  enabled: true\n  leave_at: 85\n", "t");
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_TRUE(ok->charging.enabled);
  EXPECT_DOUBLE_EQ(ok->charging.leave_at, 85.0);

  Scenario s = charging_scenario();
  s.layout.generate.chargers = 0;
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  const auto r = simulate(s, **site);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("charging"), std::string::npos);
  s.layout.generate.chargers = 2;
  s.charging.leave_at = 20;  // not above the threshold
  auto site2 = SiteModel::build(s, 2);
  ASSERT_TRUE(site2.ok());
  EXPECT_FALSE(simulate(s, **site2).ok());
}

// Every shipped scenario with a generated layout (and chargers), for an hour
// from batteries just above the threshold: robots charge, the invariants
// hold and the state times add up.
TEST(Charging, InvariantsHoldOnEveryShippedScenarioWithCharging) {
  int checked = 0;
  for (const std::filesystem::path& file : simtest::shipped_scenario_files()) {
    SCOPED_TRACE(file.string());
    auto s = load_scenario_file(file.string());
    ASSERT_TRUE(s.ok()) << s.error().message;
    if (s->layout.source != LayoutSource::kGenerate || s->layout.generate.chargers == 0) continue;
    s->shift = std::min(s->shift, Millis{3'600'000});
    s->charging.enabled = true;
    s->charging.initial = 32;
    s->charging.initial_spread = 4;
    s->charging.drain_per_hour = 12;
    s->charging.rate_per_hour = 120;
    s->charging.critical = 29;  // the robots starting below it leave service parked, at once
    const auto run = run_scenario(*s);
    ASSERT_TRUE(run.site);
    expect_state_times_add_up(run.result);
    ASSERT_TRUE(run.result.charging);
    EXPECT_GT(run.result.charging->charges, 0);
    EXPECT_GT(run.result.lines_picked, 0);
    ++checked;
  }
  EXPECT_GE(checked, 4);
}

}  // namespace
}  // namespace fleetpick::sim
