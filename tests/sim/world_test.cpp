// The steppable world (sim/world.h): stepping it in small or random steps
// gives exactly simulate()'s results; live orders submitted with
// scenario_orders = false are picked and packed; external pickers driven by
// hand complete an order with a short line; the observer sees events before
// the controller handles them.
#include "fleetpick/sim/world.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "fleetpick/core/rng.h"
#include "fleetpick/orders/stream.h"
#include "fleetpick/sim/output.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

namespace ctl = fleetpick::controller;

std::vector<std::string> files_of(const Scenario& s, const SiteModel& site, const SimResult& r) {
  std::vector<std::string> out;
  for (const RunFile& f : run_files(s, site, r)) out.push_back(f.name + "\n" + f.content);
  return out;
}

struct Fixture {
  Scenario scenario;
  std::unique_ptr<SiteModel> site;
};

Fixture make(Scenario s) {
  auto site = SiteModel::build(s, 2);
  EXPECT_TRUE(site.ok()) << (site.ok() ? "" : site.error().message);
  return Fixture{std::move(s), site ? std::move(site).value() : nullptr};
}

std::unique_ptr<World> make_world(const Fixture& f, WorldOptions options) {
  auto world = World::create(f.scenario, *f.site, options);
  EXPECT_TRUE(world.ok()) << (world.ok() ? "" : world.error().message);
  return world ? std::move(world).value() : nullptr;
}

TEST(World, SteppingEverySecondGivesSimulatesResultsByteForByte) {
  Scenario s = default_scenario();
  s.output.event_log = true;  // every event, in order, is compared too
  const Fixture f = make(s);
  ASSERT_TRUE(f.site);
  auto reference = simulate(f.scenario, *f.site);
  ASSERT_TRUE(reference.ok()) << reference.error().message;

  auto world = make_world(f, {});
  ASSERT_TRUE(world);
  // An observer must not change anything; it also checks that an event is
  // seen before the controller handles it (the robot still has its orders).
  uint64_t events = 0, commands = 0, unloaded_with_orders = 0, unloaded = 0;
  world->set_observer([&](Millis, const ctl::Event* e, const ctl::Command* c) {
    if (e) {
      ++events;
      if (const auto* u = std::get_if<ctl::RobotUnloaded>(e)) {
        ++unloaded;
        if (!world->controller().robot(u->robot)->orders.empty()) ++unloaded_with_orders;
      }
    }
    if (c) ++commands;
  });
  for (Millis t{0}; t < s.shift; t += Millis{1000}) {
    ASSERT_TRUE(world->advance_to(t).ok());
    ASSERT_EQ(world->now(), t);
    // The books are readable between steps.
    ASSERT_LE(world->books().visits.size(), reference->visits.size());
  }
  ASSERT_TRUE(world->advance_to(s.shift).ok());
  auto stepped = world->finish();
  ASSERT_TRUE(stepped.ok()) << stepped.error().message;
  EXPECT_EQ(files_of(s, *f.site, *stepped), files_of(s, *f.site, *reference));
  EXPECT_EQ(stepped->events, reference->events);
  EXPECT_GT(events, 1000u);
  EXPECT_GT(commands, events / 2);
  EXPECT_GT(unloaded, 0u);
  EXPECT_EQ(unloaded_with_orders, unloaded);
}

TEST(World, SteppingAtRandomTimesGivesSimulatesResults) {
  const Fixture f = make(simtest::small_scenario());
  ASSERT_TRUE(f.site);
  auto reference = simulate(f.scenario, *f.site, /*replication=*/3);
  ASSERT_TRUE(reference.ok());
  WorldOptions options;
  options.replication = 3;
  auto world = make_world(f, options);
  ASSERT_TRUE(world);
  Rng rng(7);  // our own generator: the same steps on every standard library
  size_t steps = 0;
  while (world->now() < f.scenario.shift) {
    // Half the steps land exactly on the next event.
    Millis t = world->now() + Millis{rng.uniform_int(0, 20'000)};
    if (auto next = world->next_event_time(); next && rng.uniform_int(0, 1) == 0) t = *next;
    ASSERT_TRUE(world->advance_to(std::min(t, f.scenario.shift)).ok());
    ++steps;
  }
  auto stepped = world->finish();
  ASSERT_TRUE(stepped.ok());
  EXPECT_GT(steps, 100u);
  EXPECT_EQ(files_of(f.scenario, *f.site, *stepped), files_of(f.scenario, *f.site, *reference));
}

TEST(World, AdvanceBackwardsIsRefused) {
  const Fixture f = make(simtest::small_scenario());
  ASSERT_TRUE(f.site);
  auto world = make_world(f, {});
  ASSERT_TRUE(world);
  ASSERT_TRUE(world->advance_to(Millis{10'000}).ok());
  const Status st = world->advance_to(Millis{5'000});
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.error().message, ::testing::HasSubstr("expected a time >= now"));
}

Order live_order(const SiteModel& site, uint32_t id, size_t first_sku, int lines) {
  const auto& skus = site.warehouse().slotting.skus();
  Order o;
  o.id = OrderId{id};
  o.external_id = "LIVE-" + std::to_string(id);
  for (int i = 0; i < lines; ++i)
    o.lines.push_back(OrderLine{skus[(first_sku + static_cast<size_t>(i) * 37) % skus.size()],
                                1 + i, LineFunction::kPick});
  return o;
}

// A world of submitted orders only (no scenario orders), booked to `horizon`.
std::unique_ptr<World> submitted_orders_world(const Fixture& f, Millis horizon) {
  WorldOptions options;
  options.scenario_orders = false;
  options.horizon = horizon;
  return make_world(f, options);
}

// A world of submitted orders and external robots (1 h), whose commands to
// the robots go into `sent`.
std::unique_ptr<World> external_robot_world(const Fixture& f, std::vector<ctl::Command>& sent) {
  WorldOptions options;
  options.scenario_orders = false;
  options.robots = RobotMode::kExternal;
  options.horizon = Millis{3'600'000};
  auto world = make_world(f, options);
  if (world) world->set_robot_sink([&sent](Millis, const ctl::Command& c) { sent.push_back(c); });
  return world;
}

// The fleet by hand: every command the world sent (into `sent`) answered a
// fixed time later, until nothing is left to do. `divert` may answer a
// DriveTo itself (its status), or leave it to the fleet (nullopt).
using DriveDivert = std::function<std::optional<Status>(const ctl::DriveTo&, Millis)>;
Status run_fleet_by_hand(World& world, const std::vector<ctl::Command>& sent,
                         const DriveDivert& divert = {}) {
  size_t handled = 0;
  while (handled < sent.size() || world.next_event_time()) {
    if (handled == sent.size()) {
      if (Status st = world.advance_to(*world.next_event_time()); !st) return st;
      continue;
    }
    if (handled >= 400) return Error{"the fleet by hand: more than 400 commands"};
    const ctl::Command c = sent[handled++];
    const Millis t = world.now();
    Status st;
    if (const auto* q = std::get_if<ctl::QueueForInduction>(&c)) {
      st = world.submit(ctl::RobotAtInduction{q->robot});
    } else if (const auto* load = std::get_if<ctl::LoadOrderSet>(&c)) {
      if (st = world.advance_to(t + Millis{5'000}); st)
        st = world.submit(ctl::InductionDone{load->robot});
    } else if (const auto* drive = std::get_if<ctl::DriveTo>(&c)) {
      if (std::optional<Status> diverted = divert ? divert(*drive, t) : std::nullopt) {
        st = *diverted;
      } else if (st = world.advance_to(t + Millis{20'000}); st) {
        st = world.submit(ctl::RobotArrived{drive->robot, drive->site});
        if (st && drive->destination == ctl::Destination::kPacking) {
          if (st = world.advance_to(t + Millis{25'000}); st)
            st = world.submit(ctl::RobotUnloaded{drive->robot});
        }
      }
    }
    if (!st) return st;
  }
  return {};
}

TEST(World, SubmittedOrdersWithSparseIdsArePickedAndPacked) {
  const Fixture f = make(simtest::small_scenario());
  ASSERT_TRUE(f.site);
  auto world = submitted_orders_world(f, Millis{3 * 3'600'000});
  ASSERT_TRUE(world);
  // After a restart only unfinished orders come back: sparse, out of order.
  const std::vector<std::pair<Millis, uint32_t>> plan = {
      {Millis{60'000}, 13}, {Millis{60'000}, 7}, {Millis{300'000}, 12}, {Millis{900'000}, 2}};
  for (const auto& [at, id] : plan) {
    ASSERT_TRUE(world->advance_to(at).ok());
    ASSERT_TRUE(world->submit(ctl::OrderReceived{live_order(*f.site, id, id * 11, 3)}).ok());
  }
  // The same id twice is the controller's refusal; nothing is booked.
  EXPECT_FALSE(world->submit(ctl::OrderReceived{live_order(*f.site, 7, 1, 1)}).ok());
  EXPECT_EQ(world->books().orders.size(), plan.size());
  ASSERT_TRUE(world->advance_to(Millis{2 * 3'600'000}).ok());
  for (const auto& [at, id] : plan) {
    const auto view = world->controller().order(OrderId{id});
    ASSERT_TRUE(view);
    EXPECT_EQ(view->state, ctl::OrderState::kPacked) << "order " << id;
  }
  auto books = world->finish();
  ASSERT_TRUE(books.ok());
  ASSERT_EQ(books->orders.size(), plan.size());
  for (size_t i = 0; i < plan.size(); ++i) {
    const OrderRecord& rec = books->orders[i];
    EXPECT_EQ(rec.external_id, "LIVE-" + std::to_string(plan[i].second));
    EXPECT_EQ(rec.release, plan[i].first);
    ASSERT_TRUE(rec.packed);
    EXPECT_EQ(rec.lines_picked, 3);
  }
  EXPECT_EQ(books->lines_total, 12);
  EXPECT_EQ(books->lines_picked, 12);
  EXPECT_EQ(books->horizon, Millis{2 * 3'600'000});  // finished before the horizon: at now()
  const Status invariants = check_invariants(*books);
  EXPECT_TRUE(invariants.ok()) << invariants.error().message;
}

// The live site's late orders: submitted, neither packed nor cancelled,
// due before the time asked; always the count a scan of the books gives.
TEST(World, OpenOrdersPastDueLeaveTheCountWhenPackedOrCancelled) {
  Scenario s = simtest::small_scenario();
  s.robots.count = 1;  // one order set at a time: the rest stay queued
  s.order_server.totes_per_robot = 1;
  const Fixture f = make(s);
  ASSERT_TRUE(f.site);
  auto world = submitted_orders_world(f, Millis{4 * 3'600'000});
  ASSERT_TRUE(world);
  const auto scanned = [&](Millis at) {
    int64_t late = 0;
    for (const OrderRecord& o : world->books().orders)
      late += o.due > Millis{0} && o.due < at && !o.packed && !o.cancelled;
    return late;
  };
  // Due at 60 s, 90 s, 100 s, and none.
  const std::vector<Millis> dues = {Millis{60'000}, Millis{90'000}, Millis{100'000}, Millis{0}};
  for (uint32_t id = 0; id < dues.size(); ++id) {
    Order order = live_order(*f.site, id, id * 11, 2);
    order.due = dues[id];
    ASSERT_TRUE(world->submit(ctl::OrderReceived{order}).ok());
  }
  EXPECT_EQ(world->open_orders_past_due(Millis{60'000}), 0) << "due at 60 s: not before it";
  EXPECT_EQ(world->open_orders_past_due(Millis{60'001}), 1);
  EXPECT_EQ(world->open_orders_past_due(Millis{100'001}), 3);
  // At 120 s the robot has packed order 0 (late, but no longer open) and
  // holds order 1; 2 and 3 wait.
  ASSERT_TRUE(world->advance_to(Millis{120'000}).ok());
  const auto state = [&](uint32_t id) { return world->controller().order(OrderId{id})->state; };
  ASSERT_EQ(state(0), ctl::OrderState::kPacked);
  ASSERT_EQ(state(1), ctl::OrderState::kAssigned);
  ASSERT_EQ(state(2), ctl::OrderState::kQueued);
  EXPECT_EQ(world->open_orders_past_due(world->now()), 2);
  // Cancelled, it is not late; a due moved before now is, until cleared.
  ASSERT_TRUE(world->submit(ctl::OrderCancelled{OrderId{2}}).ok());
  EXPECT_EQ(world->open_orders_past_due(world->now()), 1);
  ASSERT_TRUE(world->submit(ctl::OrderChanged{OrderId{3}, std::nullopt, Millis{110'000}}).ok());
  EXPECT_EQ(world->open_orders_past_due(world->now()), 2);
  ASSERT_TRUE(world->submit(ctl::OrderChanged{OrderId{3}, std::nullopt, Millis{0}}).ok());
  EXPECT_EQ(world->open_orders_past_due(world->now()), 1) << "its due cleared";
  ASSERT_TRUE(world->submit(ctl::OrderChanged{OrderId{3}, std::nullopt, Millis{115'000}}).ok());
  // As the orders are packed they leave the count, always the scan's.
  EXPECT_EQ(world->open_orders_past_due(world->now()), 2);
  for (Millis t = world->now(); t <= Millis{3'600'000}; t += Millis{10'000}) {
    ASSERT_TRUE(world->advance_to(t).ok());
    EXPECT_EQ(world->open_orders_past_due(t), scanned(t)) << "at " << t.count();
  }
  EXPECT_EQ(state(1), ctl::OrderState::kPacked);
  EXPECT_EQ(state(3), ctl::OrderState::kPacked);
  EXPECT_EQ(world->open_orders_past_due(world->now()), 0) << "all packed";
  EXPECT_EQ(world->books().orders.size(), dues.size());
}

TEST(World, ExternalPickersDrivenByHandCompleteAnOrderWithAShortLine) {
  Scenario s = simtest::small_scenario();
  s.pickers.count = 2;
  const Fixture f = make(s);
  ASSERT_TRUE(f.site);
  WorldOptions options;
  options.scenario_orders = false;
  options.pickers = PickerMode::kExternal;
  auto world = make_world(f, options);
  ASSERT_TRUE(world);
  std::vector<ctl::Command> seen;
  world->set_observer([&](Millis, const ctl::Event*, const ctl::Command* c) {
    if (c && (std::holds_alternative<ctl::SendPicker>(*c) ||
              std::holds_alternative<ctl::StartPicking>(*c)))
      seen.push_back(*c);
  });
  // Picker events are the people's: a simulated-picker world refuses them.
  ASSERT_TRUE(world->submit(ctl::PickerLoggedIn{PickerId{0}, ZoneId{0}, std::nullopt}).ok());
  const OrderId order{5};
  ASSERT_TRUE(world->submit(ctl::OrderReceived{live_order(*f.site, order.value, 3, 3)}).ok());
  bool shorted = false;
  int stops = 0;
  Millis walk_estimate{-1};
  for (int step = 0;
       step < 4 * 3600 && world->controller().order(order)->state != ctl::OrderState::kPacked;
       ++step) {
    ASSERT_TRUE(world->advance_to(world->now() + Millis{1000}).ok());
    const auto task = world->controller().task(PickerId{0});
    if (!task) continue;
    if (!task->at_robot) {
      // Walking (an estimate): arrive once the estimate says so.
      const Millis eta = world->picker_time_to_arrival(PickerId{0}, world->now());
      if (walk_estimate < Millis{0}) walk_estimate = eta;
      if (eta > Millis{0}) continue;
      ASSERT_TRUE(world->submit(ctl::PickerArrived{PickerId{0}}).ok());
      continue;
    }
    // At the robot: one line now, each step.
    for (const ctl::TaskLine& line : task->lines) {
      if (line.state != ctl::LineState::kAssigned && line.state != ctl::LineState::kPicking)
        continue;
      if (!shorted && line.quantity > 1) {
        ASSERT_TRUE(world->submit(ctl::LineShort{PickerId{0}, line.line, line.quantity - 1}).ok());
        shorted = true;
      } else {
        ASSERT_TRUE(world->submit(ctl::LineConfirmed{PickerId{0}, line.line}).ok());
      }
      if (!world->controller().task(PickerId{0}) ||
          world->controller().task(PickerId{0})->robot != task->robot)
        ++stops;
      break;
    }
  }
  const auto view = world->controller().order(order);
  ASSERT_EQ(view->state, ctl::OrderState::kPacked);
  int short_lines = 0;
  for (const ctl::LineView& line : view->lines) short_lines += line.state == ctl::LineState::kShort;
  EXPECT_EQ(short_lines, 1);
  EXPECT_GE(stops, 1);
  EXPECT_GT(walk_estimate, Millis{0});
  // Not simulated: the world sent the picker and started picking, nothing more.
  EXPECT_FALSE(seen.empty());
  EXPECT_TRUE(std::holds_alternative<ctl::SendPicker>(seen.front()));

  const SimResult& books = world->books();
  ASSERT_EQ(books.orders.size(), 1u);
  EXPECT_TRUE(books.orders[0].packed);
  EXPECT_EQ(books.lines_picked, 3);
  EXPECT_EQ(books.lines_short, 1);
  EXPECT_EQ(books.units_picked, 1 + 2 + 3 - 1);
  int served = 0;
  for (const VisitRecord& v : books.visits) {
    if (!v.served) continue;
    ++served;
    EXPECT_EQ(v.picker, 0);
    EXPECT_GE(v.service_end, v.dwell_end);
  }
  EXPECT_EQ(served, stops);
  auto result = world->finish();
  ASSERT_TRUE(result.ok());
  const Status invariants = check_invariants(*result);
  EXPECT_TRUE(invariants.ok()) << invariants.error().message;
}

TEST(World, EstimatedPickerKnowledgeAnswersFromTheEstimatesAndKeepsTheInvariants) {
  Scenario s = simtest::small_scenario();
  // The rule that weighs walks and services still to go: the estimates
  // matter to it (a region rule sees only positions, which the estimate
  // has exactly while nobody is turned round).
  s.policy.rule = NextItemRule::kExpectedGain;
  const Fixture f = make(s);
  ASSERT_TRUE(f.site);
  auto exact = simulate(s, *f.site);
  ASSERT_TRUE(exact.ok());
  s.pickers.position_knowledge = PositionKnowledge::kEstimated;
  auto estimated = simulate(s, *f.site);
  ASSERT_TRUE(estimated.ok()) << estimated.error().message;
  const Status invariants = check_invariants(*estimated);
  EXPECT_TRUE(invariants.ok()) << invariants.error().message;
  EXPECT_GT(estimated->lines_picked, 0);
  // The controller is answered from the estimates: a picking picker's
  // service remaining is the mean per line, not its drawn service.
  WorldOptions options;
  const Scenario exact_scenario = simtest::small_scenario();  // outlives its world
  auto exact_world = World::create(exact_scenario, *f.site, options);
  auto estimated_world = World::create(s, *f.site, options);
  ASSERT_TRUE(exact_world.ok() && estimated_world.ok());
  int differ = 0, picking = 0;
  for (Millis t{0}; t < Millis{1'800'000}; t += Millis{5'000}) {
    ASSERT_TRUE((*exact_world)->advance_to(t).ok());
    ASSERT_TRUE((*estimated_world)->advance_to(t).ok());
    for (uint32_t p = 0; p < static_cast<uint32_t>(s.pickers.count); ++p) {
      const auto view = (*estimated_world)->controller().picker(PickerId{p});
      if (view->state != ctl::PickerState::kPicking) continue;
      ++picking;
      const Millis est = (*estimated_world)->picker_service_remaining(PickerId{p}, t);
      EXPECT_LE(est.count(), (*estimated_world)->controller().config().mean_stop_service.count() *
                                 (*estimated_world)->controller().task(PickerId{p})->lines.size());
      differ += est != (*exact_world)->picker_service_remaining(PickerId{p}, t);
    }
  }
  EXPECT_GT(picking, 10);
  EXPECT_GT(differ, picking / 2);
}

// expected_gain through the controller on the zoned site, where it pays
// (docs/dwell-policy.md): the controller's snapshot has every input the rule
// needs (with a malformed one it would never skip), and each skip records
// the gains it chose by: the chosen stop's is the largest and positive.
TEST(World, ExpectedGainSkipsOnTheZonedSiteAndRecordsTheGainsItChoseBy) {
  auto s = load_scenario_file(FLEETPICK_SOURCE_DIR "/scenarios/zoned-pickers.yaml");
  ASSERT_TRUE(s.ok()) << s.error().message;
  s->policy.skipping_enabled = true;
  s->policy.rule = NextItemRule::kExpectedGain;
  s->shift = Millis{3'600'000};
  const Fixture f = make(*s);
  ASSERT_TRUE(f.site);
  auto world = make_world(f, {});
  ASSERT_TRUE(world);
  int skips = 0, kept = 0;
  world->set_observer([&](Millis, const ctl::Event*, const ctl::Command* c) {
    const auto* asked = c ? std::get_if<ctl::PolicyAsked>(c) : nullptr;
    if (asked == nullptr) return;
    if (!asked->decision.skipped) {
      ++kept;
      return;
    }
    ++skips;
    const auto& candidates = asked->decision.candidates;
    ASSERT_FALSE(candidates.empty());
    const auto best =
        std::max_element(candidates.begin(), candidates.end(),
                         [](const auto& a, const auto& b) { return a.score < b.score; });
    EXPECT_EQ(best->site, asked->decision.chosen);
    EXPECT_GT(best->score, 0.0) << "a gain in seconds";
  });
  ASSERT_TRUE(world->advance_to(f.scenario.shift).ok());
  EXPECT_GT(skips, 20);
  EXPECT_GT(kept, skips);
  auto result = world->finish();
  ASSERT_TRUE(result.ok());
  const Status invariants = check_invariants(*result);
  EXPECT_TRUE(invariants.ok()) << invariants.error().message;
}

TEST(World, PickerEventsAreRefusedWhenPickersAreSimulated) {
  const Fixture f = make(simtest::small_scenario());
  ASSERT_TRUE(f.site);
  auto world = make_world(f, {});
  ASSERT_TRUE(world);
  const Status st = world->submit(ctl::PickerArrived{PickerId{0}});
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.error().message, ::testing::HasSubstr("simulated pickers"));
  EXPECT_FALSE(world->submit(ctl::RobotIdle{RobotId{0}}).ok());
}

TEST(World, ExternalRobotsAreDrivenThroughTheSinkAndBookedFromTheirReports) {
  Scenario s = simtest::small_scenario();
  s.robots.count = 2;
  s.pickers.count = 1;
  s.order_server.totes_per_robot = 1;
  const Fixture f = make(s);
  ASSERT_TRUE(f.site);
  {
    // A simulated fleet takes no reports from outside.
    auto simulated = make_world(f, {});
    ASSERT_TRUE(simulated);
    const Status st = simulated->submit(ctl::RobotAtInduction{RobotId{0}});
    ASSERT_FALSE(st.ok());
    EXPECT_THAT(st.error().message, ::testing::HasSubstr("simulated robots"));
  }
  std::vector<ctl::Command> sent;
  auto world = external_robot_world(f, sent);
  ASSERT_TRUE(world);
  const Point2 reported{1.5, 2.5};
  world->set_robot_locator([&](RobotId robot, Millis) -> std::optional<Point2> {
    if (robot.value == 1) return reported;
    return std::nullopt;
  });
  EXPECT_EQ(world->robot_position(RobotId{1}, world->now()).x, reported.x);
  ASSERT_TRUE(world->submit(ctl::OrderReceived{live_order(*f.site, 0, 5, 3)}).ok());
  const Status fleet = run_fleet_by_hand(*world, sent);
  ASSERT_TRUE(fleet.ok()) << fleet.error().message;
  // A report that does not fit is the controller's refusal.
  EXPECT_FALSE(world->submit(ctl::InductionDone{RobotId{0}}).ok());
  EXPECT_FALSE(world->submit(ctl::RobotArrived{RobotId{9}, SiteId{0}}).ok());
  EXPECT_EQ(world->controller().order(OrderId{0})->state, ctl::OrderState::kPacked);
  // Robot 0 went out, home, and parked.
  EXPECT_TRUE(std::holds_alternative<ctl::Park>(sent.back()));
  auto books = world->finish();
  ASSERT_TRUE(books.ok()) << books.error().message;
  EXPECT_EQ(books->lines_picked, 3);
  ASSERT_FALSE(books->visits.empty());
  for (const VisitRecord& v : books->visits) EXPECT_TRUE(v.served);
  EXPECT_TRUE(books->orders.at(0).packed);
  EXPECT_GT(books->robot_distance_m, 0);
  const int64_t robot_ms =
      std::accumulate(books->robot_state_ms.begin(), books->robot_state_ms.end(), int64_t{0});
  EXPECT_EQ(robot_ms, 2 * books->horizon.count());  // every robot's time is booked
  const Status invariants = check_invariants(*books);
  EXPECT_TRUE(invariants.ok()) << invariants.error().message;
}

// A robot taken out of service with two orders, a unit of each picked: the
// WMS cancels one while the robot is out. Back in service, the robot brings
// the other's open lines and packs it; the cancelled one is not packed, its
// picked lines stay ordered and picked, its open ones leave the totals, and
// every invariant holds (picked <= ordered, every unit picked once).
TEST(World, AnOrderCancelledWhileItsRobotIsOutOfServiceLeavesTheRobotAndTheTotals) {
  Scenario scenario = simtest::small_scenario();
  scenario.order_server.totes_per_robot = 2;
  const Fixture f = make(scenario);
  std::vector<ctl::Command> sent;
  auto world = external_robot_world(f, sent);
  ASSERT_TRUE(world);
  ASSERT_TRUE(world->submit(ctl::OrderReceived{live_order(*f.site, 0, 5, 3)}).ok());
  ASSERT_TRUE(world->submit(ctl::OrderReceived{live_order(*f.site, 1, 11, 3)}).ok());
  const auto picked_lines = [&](uint32_t o) {
    const auto view = world->controller().order(OrderId{o});
    int n = 0;
    for (const auto& line : view->lines) n += line.state == ctl::LineState::kPicked;
    return n;
  };
  bool taken_out = false;
  const Status fleet = run_fleet_by_hand(
      *world, sent, [&](const ctl::DriveTo& drive, Millis t) -> std::optional<Status> {
        if (taken_out || drive.destination != ctl::Destination::kStop || picked_lines(0) == 0 ||
            picked_lines(1) == 0)
          return std::nullopt;
        // On its way to the next stop: out of service, and order 0 cancelled.
        taken_out = true;
        if (Status st = world->submit(ctl::RobotOutOfService{drive.robot}); !st) return st;
        const int64_t lines_before = world->books().lines_total;
        const int open_lines = 3 - picked_lines(0);
        if (Status st = world->submit(ctl::OrderCancelled{OrderId{0}}); !st) return st;
        EXPECT_EQ(world->books().lines_total, lines_before - open_lines);
        if (Status st = world->advance_to(t + Millis{60'000}); !st) return st;
        return world->submit(ctl::RobotBackInService{drive.robot, std::nullopt});
      });
  ASSERT_TRUE(fleet.ok()) << fleet.error().message;
  ASSERT_TRUE(taken_out) << "the robot never had a unit of both orders between two stops";
  EXPECT_EQ(world->controller().order(OrderId{0})->robot,
            world->controller().order(OrderId{1})->robot)
      << "one robot took both";
  EXPECT_EQ(world->controller().order(OrderId{0})->state, ctl::OrderState::kCancelled);
  EXPECT_EQ(world->controller().order(OrderId{1})->state, ctl::OrderState::kPacked);
  auto books = world->finish();
  ASSERT_TRUE(books.ok()) << books.error().message;
  EXPECT_TRUE(books->orders.at(0).cancelled);
  EXPECT_FALSE(books->orders.at(0).packed) << "a cancelled order is not packed";
  EXPECT_TRUE(books->orders.at(1).packed);
  EXPECT_EQ(books->lines_total, books->lines_picked);
  EXPECT_EQ(books->units_total, books->units_picked);
  const Status invariants = check_invariants(*books);
  EXPECT_TRUE(invariants.ok()) << invariants.error().message;
}

TEST(World, TimesOneDecisionPerControllerCallOnlyWhenAsked) {
  const Fixture f = make(simtest::small_scenario());
  for (const bool timed : {false, true}) {
    WorldOptions options;
    options.time_decisions = timed;
    auto world = make_world(f, options);
    ASSERT_NE(world, nullptr);
    // create() already brought the fleet on shift, unobserved.
    const size_t at_create = world->decision_nanos().size();
    EXPECT_EQ(at_create > 0, timed);
    size_t events = 0;
    world->set_observer(
        [&](Millis, const ctl::Event* e, const ctl::Command*) { events += e != nullptr; });
    ASSERT_TRUE(world->advance_to(Millis{30 * 60 * 1000}).ok());
    ASSERT_GT(events, 100u);
    EXPECT_EQ(world->decision_nanos().size() - at_create, timed ? events : 0u);
  }
}

// Generated orders are drawn at their release: the books hold exactly the
// orders released so far, in release order, and by the end every order of
// the stream (generate_orders) with its own release time.
TEST(World, GeneratedOrdersAreBookedAtTheirRelease) {
  const Fixture f = make(simtest::small_scenario());
  auto world = World::create(f.scenario, *f.site, WorldOptions{});
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto all = generate_orders(f.scenario.orders.stream, f.site->warehouse(), f.scenario.shift,
                             f.scenario.seed);
  ASSERT_TRUE(all.ok());
  ASSERT_GT(all->size(), 20u);
  EXPECT_TRUE((*world)->books().orders.empty());
  for (const Millis t : {Millis{60'000}, f.scenario.shift / 3, f.scenario.shift / 2}) {
    ASSERT_TRUE((*world)->advance_to(t).ok());
    const size_t released = static_cast<size_t>(
        std::count_if(all->begin(), all->end(), [&](const Order& o) { return o.release <= t; }));
    EXPECT_EQ((*world)->books().orders.size(), released) << "at " << t.count() << " ms";
  }
  ASSERT_TRUE((*world)->advance_to(f.scenario.shift).ok());
  auto books = (*world)->finish();
  ASSERT_TRUE(books.ok());
  ASSERT_EQ(books->orders.size(), all->size());
  for (size_t o = 0; o < all->size(); ++o) {
    EXPECT_EQ(books->orders[o].external_id, (*all)[o].external_id);
    EXPECT_EQ(books->orders[o].release, (*all)[o].release);
  }
}

// ---- Pausing a simulated robot (World::set_robot_paused) ------------------

// The first entry of `event` for robot r at or after t (nullopt: none).
std::optional<Millis> first_log(const SimResult& books, const char* event, int32_t r, Millis t) {
  for (const EventLogEntry& e : books.event_log)
    if (e.robot == r && e.at >= t && e.event == event) return e.at;
  return std::nullopt;
}

Fixture logged_small_site() {
  Scenario s = simtest::small_scenario();
  s.shift = Millis{2 * 3'600'000};
  s.output.event_log = true;
  return make(s);
}

// Runs the world to its horizon: its books must keep the invariants.
void expect_invariants_at_the_end(World& world) {
  ASSERT_TRUE(world.advance_to(world.horizon()).ok());
  auto books = world.finish();
  ASSERT_TRUE(books.ok()) << books.error().message;
  EXPECT_TRUE(check_invariants(*books).ok());
}

TEST(World, APausedDrivingRobotStopsWhereItIsAndArrivesLaterByThePausedTime) {
  const Fixture f = logged_small_site();
  ASSERT_TRUE(f.site);
  auto reference = make_world(f, {});
  ASSERT_TRUE(reference);
  ASSERT_TRUE(reference->advance_to(Millis{3'600'000}).ok());
  const auto arrived = first_log(reference->books(), "arrive_stop", 0, Millis{0});
  ASSERT_TRUE(arrived);
  // Robot 0 is on its first drive to a stop a second before it arrives.
  const Millis paused_at = *arrived - Millis{1000};
  constexpr Millis kHeld{30'000};

  auto world = make_world(f, {});
  ASSERT_TRUE(world);
  ASSERT_TRUE(world->advance_to(paused_at).ok());
  ASSERT_EQ(world->controller().robot(RobotId{0})->state, ctl::RobotState::kDrivingToStop);
  const Point2 where = world->robot_position(RobotId{0}, paused_at);
  ASSERT_TRUE(world->set_robot_paused(RobotId{0}, true).ok());
  EXPECT_TRUE(world->robot_paused(RobotId{0}));
  ASSERT_TRUE(world->set_robot_paused(RobotId{0}, true).ok());  // paused already: no change
  ASSERT_TRUE(world->advance_to(paused_at + kHeld).ok());
  const Point2 still = world->robot_position(RobotId{0}, paused_at + kHeld);
  EXPECT_EQ(still.x, where.x);
  EXPECT_EQ(still.y, where.y);
  EXPECT_FALSE(first_log(world->books(), "arrive_stop", 0, Millis{0}));
  ASSERT_TRUE(world->set_robot_paused(RobotId{0}, false).ok());
  EXPECT_FALSE(world->robot_paused(RobotId{0}));
  ASSERT_TRUE(world->advance_to(paused_at + 2 * kHeld).ok());
  EXPECT_EQ(first_log(world->books(), "arrive_stop", 0, Millis{0}), *arrived + kHeld);

  expect_invariants_at_the_end(*world);
}

TEST(World, ARobotPausedAtAStopIsServedThereAndDrivesOnOnlyWhenResumed) {
  const Fixture f = logged_small_site();
  ASSERT_TRUE(f.site);
  auto reference = make_world(f, {});
  ASSERT_TRUE(reference);
  ASSERT_TRUE(reference->advance_to(reference->horizon()).ok());
  // A robot whose first served stop is followed by another stop: the drive
  // between the two is its own (no traffic), whatever the others do.
  int32_t robot = -1;
  Millis arrived{0}, served{0}, next{0};
  for (int32_t r = 0; r < f.scenario.robots.count && robot < 0; ++r) {
    const auto a = first_log(reference->books(), "arrive_stop", r, Millis{0});
    if (!a) continue;
    const auto d = first_log(reference->books(), "service_done", r, *a);
    if (!d) continue;
    const auto n = first_log(reference->books(), "arrive_stop", r, *d);
    const auto u = first_log(reference->books(), "unload_start", r, *d);
    if (n && (!u || *n < *u)) robot = r, arrived = *a, served = *d, next = *n;
  }
  ASSERT_GE(robot, 0) << "no robot went from one stop to another";
  const RobotId id{static_cast<uint32_t>(robot)};

  auto world = make_world(f, {});
  ASSERT_TRUE(world);
  ASSERT_TRUE(world->advance_to(arrived).ok());
  ASSERT_TRUE(world->set_robot_paused(id, true).ok());
  const Millis resume = served + Millis{120'000};
  ASSERT_TRUE(world->advance_to(resume).ok());
  // Served as in the reference, and still standing at its stop.
  EXPECT_EQ(first_log(world->books(), "service_done", robot, arrived), served);
  const Point2 stop = world->robot_position(id, arrived);
  const Point2 now = world->robot_position(id, resume);
  EXPECT_EQ(now.x, stop.x);
  EXPECT_EQ(now.y, stop.y);
  EXPECT_FALSE(first_log(world->books(), "arrive_stop", robot, served));
  ASSERT_TRUE(world->set_robot_paused(id, false).ok());
  ASSERT_TRUE(world->advance_to(resume + (next - served) + Millis{1}).ok());
  EXPECT_EQ(first_log(world->books(), "arrive_stop", robot, served), resume + (next - served));

  expect_invariants_at_the_end(*world);
}

TEST(World, PausingIsRefusedForExternalRobotsUnknownRobotsAndDrivesInTrafficZones) {
  const Fixture f = logged_small_site();
  ASSERT_TRUE(f.site);
  auto world = make_world(f, {});
  ASSERT_TRUE(world);
  const Status unknown = world->set_robot_paused(RobotId{999}, true);
  ASSERT_FALSE(unknown.ok());
  EXPECT_THAT(unknown.error().message, ::testing::HasSubstr("robots 0 to"));

  WorldOptions external;
  external.robots = RobotMode::kExternal;
  auto fleet = make_world(f, external);
  ASSERT_TRUE(fleet);
  const Status theirs = fleet->set_robot_paused(RobotId{0}, true);
  ASSERT_FALSE(theirs.ok());
  EXPECT_THAT(theirs.error().message, ::testing::HasSubstr("through their fleet"));

  Scenario zoned = f.scenario;
  zoned.traffic.model = TrafficModel::kZones;
  const Fixture z = make(zoned);
  ASSERT_TRUE(z.site);
  auto traffic = make_world(z, {});
  ASSERT_TRUE(traffic);
  // Parked at induction it may pause; on its first drive it may not.
  ASSERT_TRUE(traffic->set_robot_paused(RobotId{0}, true).ok());
  ASSERT_TRUE(traffic->set_robot_paused(RobotId{0}, false).ok());
  Millis t{0};
  while (traffic->controller().robot(RobotId{0})->state != ctl::RobotState::kDrivingToStop &&
         t < Millis{600'000}) {
    t += Millis{500};
    ASSERT_TRUE(traffic->advance_to(t).ok());
  }
  ASSERT_EQ(traffic->controller().robot(RobotId{0})->state, ctl::RobotState::kDrivingToStop);
  const Status driving = traffic->set_robot_paused(RobotId{0}, true);
  ASSERT_FALSE(driving.ok());
  EXPECT_THAT(driving.error().message, ::testing::HasSubstr("traffic.model: zones"));
  EXPECT_FALSE(traffic->robot_paused(RobotId{0}));
}

}  // namespace
}  // namespace fleetpick::sim
