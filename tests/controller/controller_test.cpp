// The controller alone: hand-written event sequences on a small generated
// site, a scripted WorldView, and assertions on the commands that come back.
#include "fleetpick/controller/controller.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace fleetpick::controller {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

// A 4-aisle site with 6 bays per side: small enough to build in
// milliseconds, big enough for stops far apart.
const SiteModel& test_site() {
  static const std::unique_ptr<SiteModel> site = [] {
    LayoutSection layout;
    layout.generate.aisles = 4;
    layout.generate.bays_per_side = 6;
    auto built = SiteModel::build(layout, 1);
    EXPECT_TRUE(built.ok()) << (built.ok() ? "" : built.error().message);
    return std::move(built).value();
  }();
  return *site;
}

// Where things are, as the test says.
class ScriptedWorld : public WorldView {
 public:
  explicit ScriptedWorld(const SiteModel& site) : site_(site) {}

  Point2 robot_position(RobotId robot, Millis) const override {
    auto it = robot_site.find(robot.value);
    return site_.point(it == robot_site.end() ? site_.induction_site() : it->second);
  }
  Point2 picker_position(PickerId picker, Millis) const override {
    return site_.point(picker_site.at(picker.value));
  }
  double picker_distance_to(PickerId picker, SiteId site, Millis) const override {
    return site_.distance(picker_site.at(picker.value), site.value);
  }
  Millis picker_time_to_arrival(PickerId picker, Millis) const override {
    auto it = picker_eta.find(picker.value);
    return it == picker_eta.end() ? Millis{0} : it->second;
  }
  Millis picker_service_remaining(PickerId, Millis) const override { return Millis{0}; }
  double order_rate_per_hour(Millis) const override { return 0; }

  std::map<uint32_t, size_t> robot_site, picker_site;
  std::map<uint32_t, Millis> picker_eta;

 private:
  const SiteModel& site_;
};

// A SKU at each of `n` sites, one per aisle in turn (distinct sites, far
// enough apart that no two share a policy region by accident).
std::vector<std::string> skus_at_distinct_sites(size_t n) {
  const SiteModel& site = test_site();
  const auto& skus = site.warehouse().slotting.skus();
  std::vector<std::string> chosen;
  std::vector<size_t> sites;
  for (int aisle = 1; chosen.size() < n && aisle <= 4; ++aisle)
    for (size_t i = 0; i < skus.size(); ++i) {
      const size_t s = site.site_of_sku(i);
      if (site.place(s).aisle != aisle || std::find(sites.begin(), sites.end(), s) != sites.end())
        continue;
      chosen.push_back(skus[i]);
      sites.push_back(s);
      break;
    }
  EXPECT_EQ(chosen.size(), n);
  return chosen;
}

size_t site_of(const std::string& sku) { return *test_site().site_of_sku(sku); }

Order make_order(uint32_t id, const std::vector<std::string>& skus, int priority = 0) {
  Order order;
  order.id = OrderId{id};
  order.external_id = "WMS-" + std::to_string(id);
  order.priority = priority;
  for (const std::string& sku : skus) order.lines.push_back(OrderLine{sku, 2, LineFunction::kPick});
  return order;
}

ControllerConfig test_config() {
  ControllerConfig c;
  c.totes_per_robot = 2;
  c.sequencing =
      SequencingMethod::kAsGiven;  // stops in line order: the test knows which comes first
  c.policy.max_dwell = Millis{60'000};
  c.policy.rule = NextItemRule::kNextInSequence;
  c.mean_stop_service = Millis{20'000};
  return c;
}

// The controller with its world, and the commands of the last event.
struct Harness {
  explicit Harness(ControllerConfig config = test_config())
      : world(test_site()), ctl(test_site(), config, world) {}

  std::vector<Command> send(Millis at, const Event& event) {
    std::vector<Command> out;
    const Status st = ctl.handle(at, event, out);
    EXPECT_TRUE(st.ok()) << st.error().message;
    return out;
  }
  // A picker logging in where the world has it stand (world.picker_site).
  PickerLoggedIn login(uint32_t picker, uint32_t zone) const {
    auto it = world.picker_site.find(picker);
    return PickerLoggedIn{
        PickerId{picker}, ZoneId{zone},
        SiteId{static_cast<uint32_t>(it == world.picker_site.end() ? 0 : it->second)}};
  }
  Status try_send(Millis at, const Event& event, std::vector<Command>& out) {
    return ctl.handle(at, event, out);
  }

  // Robot r takes the queued orders at induction and sets off; returns the
  // commands of InductionDone.
  std::vector<Command> induct(Millis at, uint32_t r) {
    auto load = send(at, RobotAtInduction{RobotId{r}});
    EXPECT_EQ(load.size(), 1u);
    EXPECT_TRUE(std::holds_alternative<LoadOrderSet>(load.at(0)));
    return send(at + Millis{15'000}, InductionDone{RobotId{r}});
  }

  ScriptedWorld world;
  Controller ctl;
};

template <typename T>
std::vector<T> all_of(const std::vector<Command>& commands) {
  std::vector<T> found;
  for (const Command& c : commands)
    if (const T* t = std::get_if<T>(&c)) found.push_back(*t);
  return found;
}

template <typename T>
T only(const std::vector<Command>& commands) {
  const auto found = all_of<T>(commands);
  EXPECT_EQ(found.size(), 1u);
  return found.empty() ? T{} : found.front();
}

std::vector<uint32_t> ids(const std::vector<OrderId>& orders) {
  std::vector<uint32_t> v;
  for (OrderId o : orders) v.push_back(o.value);
  return v;
}

// The orders of the order set a reply loads; the robot carries the same.
std::vector<uint32_t> loaded(const Harness& h, const std::vector<Command>& commands) {
  const auto load = only<LoadOrderSet>(commands);
  const auto robot = h.ctl.robot(load.robot);
  if (!robot) return {};
  EXPECT_EQ(load.orders, robot->orders);
  return ids(load.orders);
}

constexpr Millis t0{1'000};

// ---------------------------------------------------------------- orders ----

TEST(ControllerOrders, AnOrderSetTakesKOrdersByPriorityThenAge) {
  Harness h;
  const auto skus = skus_at_distinct_sites(3);
  EXPECT_THAT(h.send(t0, RobotIdle{RobotId{0}}), IsEmpty());
  // The first order calls the parked robot to induction.
  EXPECT_THAT(all_of<QueueForInduction>(h.send(t0, OrderReceived{make_order(0, {skus[0]})})),
              testing::SizeIs(1));
  EXPECT_THAT(h.send(t0 + Millis{1}, OrderReceived{make_order(1, {skus[1]})}), IsEmpty());
  EXPECT_THAT(h.send(t0 + Millis{2}, OrderReceived{make_order(2, {skus[2]}, /*priority=*/5)}),
              IsEmpty());

  const auto load = h.send(t0 + Millis{3}, RobotAtInduction{RobotId{0}});
  EXPECT_EQ(only<LoadOrderSet>(load).robot, RobotId{0});
  // K = 2: the rush order first, then the oldest.
  EXPECT_THAT(loaded(h, load), ElementsAre(2u, 0u));
  EXPECT_EQ(h.ctl.order(OrderId{2})->state, OrderState::kAssigned);
  EXPECT_EQ(h.ctl.order(OrderId{0})->robot, RobotId{0});
  EXPECT_EQ(h.ctl.order(OrderId{1})->state, OrderState::kQueued);
  EXPECT_EQ(h.ctl.queued_orders(), 1u);
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kInducting);
}

TEST(ControllerOrders, ParkedRobotsAreCalledOnePerOrderSetOfWork) {
  Harness h;  // K = 2
  const auto skus = skus_at_distinct_sites(3);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  EXPECT_EQ(only<QueueForInduction>(h.send(t0, OrderReceived{make_order(0, {skus[0]})})).robot,
            RobotId{0});
  // Two orders are one set: robot 0, already called, takes both.
  EXPECT_THAT(h.send(t0, OrderReceived{make_order(1, {skus[1]})}), IsEmpty());
  // A third is more than robot 0 will take: robot 1 is called too.
  EXPECT_EQ(only<QueueForInduction>(h.send(t0, OrderReceived{make_order(2, {skus[2]})})).robot,
            RobotId{1});
}

TEST(ControllerOrders, ARobotWhoseWorkWentAheadIsParked) {
  Harness h;
  const auto skus = skus_at_distinct_sites(1);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, {skus[0]})});
  h.send(t0, OrderCancelled{OrderId{0}});
  EXPECT_EQ(only<Park>(h.send(t0 + Millis{5}, RobotAtInduction{RobotId{0}})).robot, RobotId{0});
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kParked);
}

TEST(ControllerOrders, CancelIsRefusedOnceTheOrderIsOnARobot) {
  Harness h;
  const auto skus = skus_at_distinct_sites(2);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, {skus[0]})});
  h.send(t0, OrderReceived{make_order(1, {skus[1]})});
  h.send(t0, OrderReceived{make_order(2, {skus[1]})});
  h.send(t0 + Millis{1}, RobotAtInduction{RobotId{0}});  // takes 0 and 1

  std::vector<Command> out;
  const Status refused = h.try_send(t0 + Millis{2}, OrderCancelled{OrderId{1}}, out);
  ASSERT_FALSE(refused.ok());
  EXPECT_THAT(refused.error().message, HasSubstr("only a queued order, or one held by a robot "
                                                 "out of service, can be cancelled"));
  EXPECT_THAT(refused.error().message, HasSubstr("on robot 0 (inducting)"));
  EXPECT_THAT(out, IsEmpty());
  EXPECT_EQ(h.ctl.order(OrderId{1})->state, OrderState::kAssigned);

  // Still queued: cancelled, and no robot ever gets it.
  EXPECT_TRUE(h.try_send(t0 + Millis{3}, OrderCancelled{OrderId{2}}, out).ok());
  EXPECT_EQ(h.ctl.order(OrderId{2})->state, OrderState::kCancelled);
  EXPECT_EQ(h.ctl.queued_orders(), 0u);
  // Unknown orders are named.
  const Status unknown = h.try_send(t0 + Millis{4}, OrderCancelled{OrderId{9}}, out);
  ASSERT_FALSE(unknown.ok());
  EXPECT_THAT(unknown.error().message, HasSubstr("order 9 is unknown"));
}

TEST(ControllerOrders, APriorityChangeReordersTheQueue) {
  Harness h;
  const auto skus = skus_at_distinct_sites(3);
  h.send(t0, RobotIdle{RobotId{0}});
  for (uint32_t o = 0; o < 3; ++o) h.send(t0 + Millis{o}, OrderReceived{make_order(o, {skus[o]})});
  h.send(t0 + Millis{5}, OrderChanged{OrderId{2}, 3, std::nullopt});
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{6}, RobotAtInduction{RobotId{0}})), ElementsAre(2u, 0u));
}

TEST(ControllerOrders, AnUnknownSkuIsRefusedAndNothingIsAdded) {
  Harness h;
  std::vector<Command> out;
  const Status st = h.try_send(t0, OrderReceived{make_order(0, {"NO-SUCH-SKU"})}, out);
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.error().message, HasSubstr("SKU 'NO-SUCH-SKU' not found"));
  EXPECT_FALSE(h.ctl.order(OrderId{0}).has_value());
  EXPECT_EQ(h.ctl.queued_orders(), 0u);
}

TEST(ControllerOrders, TheBacklogKeepsRobotsTimesKOrdersQueued) {
  Harness h;  // K = 2
  const auto skus = skus_at_distinct_sites(1);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  BacklogReceived backlog;
  for (uint32_t o = 0; o < 10; ++o)
    backlog.orders.push_back(make_order(o, {skus[0]}, o == 7 ? 1 : 0));
  const auto out = h.send(t0, backlog);
  EXPECT_EQ(h.ctl.queued_orders(), 4u);
  EXPECT_EQ(h.ctl.backlog_orders(), 6u);
  EXPECT_THAT(all_of<QueueForInduction>(out), testing::SizeIs(2));
  // Each order taken pulls the next from the backlog at once: the rush
  // order 7 is not in the queue yet, so robot 0 takes 0 and 1.
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{1}, RobotAtInduction{RobotId{0}})), ElementsAre(0u, 1u));
  EXPECT_EQ(h.ctl.queued_orders(), 4u);
  EXPECT_EQ(h.ctl.backlog_orders(), 4u);
}

// ----------------------------------------------------------------- dwell ----

TEST(ControllerDwell, PastMaxDwellWithAnotherItemLeftTheRobotLeavesAndResequences) {
  Harness h;
  const auto skus = skus_at_distinct_sites(3);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  const auto drive = only<DriveTo>(h.induct(t0, 0));
  const size_t a = site_of(skus[0]), b = site_of(skus[1]), c = site_of(skus[2]);
  EXPECT_EQ(drive.site.value, a);
  EXPECT_EQ(drive.destination, Destination::kStop);

  // Nobody to send: only the dwell check, at max dwell.
  const Millis arrive = t0 + Millis{40'000};
  const auto arrival = h.send(arrive, RobotArrived{RobotId{0}, SiteId{static_cast<uint32_t>(a)}});
  const auto timer = only<SetTimer>(arrival);
  EXPECT_EQ(timer.key, (TimerKey{TimerKind::kDwellCheck, RobotId{0}}));
  EXPECT_EQ(timer.at, arrive + Millis{60'000});
  EXPECT_THAT(all_of<SendPicker>(arrival), IsEmpty());
  EXPECT_EQ(h.ctl.waiting_robots(), 1u);

  const auto skip = h.send(timer.at, TimerFired{timer.key});
  ASSERT_EQ(skip.size(), 3u);
  const auto& asked = std::get<PolicyAsked>(skip[0]);
  EXPECT_EQ(asked.robot, RobotId{0});
  EXPECT_TRUE(asked.decision.skipped);
  EXPECT_EQ(asked.decision.chosen, SiteId{static_cast<uint32_t>(b)});
  EXPECT_EQ(asked.decision.max_dwell, Millis{60'000});
  EXPECT_EQ(asked.decision.rule, NextItemRule::kNextInSequence);
  // Every other remaining stop, in the old order (next_in_sequence scores
  // them all 0 and takes the first).
  ASSERT_EQ(asked.decision.candidates.size(), 2u);
  EXPECT_EQ(asked.decision.candidates[0].site.value, b);
  EXPECT_EQ(asked.decision.candidates[1].site.value, c);
  const auto leave = std::get<LeaveStop>(skip[1]);
  EXPECT_EQ(leave.site.value, a);
  EXPECT_FALSE(leave.picker_en_route.has_value());
  EXPECT_EQ(std::get<DriveTo>(skip[2]).site.value, b);
  // kSkippedLast: the chosen item, the others in order, the skipped one last.
  const auto robot = *h.ctl.robot(RobotId{0});
  ASSERT_EQ(robot.stops.size(), 3u);
  EXPECT_EQ(robot.stops[0].value, b);
  EXPECT_EQ(robot.stops[1].value, c);
  EXPECT_EQ(robot.stops[2].value, a);
  EXPECT_EQ(robot.state, RobotState::kDrivingToStop);
  EXPECT_EQ(h.ctl.waiting_robots(), 0u);
  EXPECT_EQ(h.ctl.counters().skips, 1u);
}

TEST(ControllerDwell, ALastItemIsNeverAskedAbout) {
  Harness h;
  const auto skus = skus_at_distinct_sites(1);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  // ¶0065: with no other item, the robot waits; no timer at all.
  EXPECT_THAT(h.send(t0 + Millis{30'000},
                     RobotArrived{RobotId{0}, SiteId{static_cast<uint32_t>(site_of(skus[0]))}}),
              IsEmpty());
}

TEST(ControllerDwell, KeepWaitingForAPickerOnTheWayGetsARecheckTimer) {
  Harness h;
  const auto skus = skus_at_distinct_sites(2);
  const size_t a = site_of(skus[0]);
  h.world.picker_site[0] = site_of(skus[1]);
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  const Millis arrive = t0 + Millis{40'000};
  const auto arrival = h.send(arrive, RobotArrived{RobotId{0}, SiteId{static_cast<uint32_t>(a)}});
  const auto send = only<SendPicker>(arrival);
  EXPECT_EQ(send.picker, PickerId{0});
  EXPECT_EQ(send.robot, RobotId{0});
  EXPECT_EQ(send.site.value, a);
  EXPECT_EQ(h.ctl.picker(PickerId{0})->state, PickerState::kWalking);

  // At max dwell the picker is still 40 s away: it waits for it (claim 1
  // skips only items without assistance) and asks again after recheck.
  h.world.picker_eta[0] = Millis{40'000};
  const Millis check = arrive + Millis{60'000};
  const auto out = h.send(check, TimerFired{TimerKey{TimerKind::kDwellCheck, RobotId{0}}});
  ASSERT_EQ(out.size(), 2u);
  const auto& asked = std::get<PolicyAsked>(out[0]);
  EXPECT_EQ(asked.picker_en_route, PickerId{0});
  EXPECT_FALSE(asked.decision.skipped);
  EXPECT_THAT(asked.decision.candidates, IsEmpty());
  const auto recheck = std::get<SetTimer>(out[1]);
  EXPECT_EQ(recheck.key.kind, TimerKind::kDwellCheck);
  EXPECT_EQ(recheck.at, check + test_config().policy.recheck_interval);
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kDwelling);
}

TEST(ControllerDwell, ASkipRedirectsThePickerWalkingToTheRobot) {
  ControllerConfig config = test_config();
  config.policy.skip_if_picker_en_route = true;
  config.policy.en_route_eta_threshold = Millis{10'000};
  Harness h(config);
  const auto skus = skus_at_distinct_sites(2);
  h.world.picker_site[0] = site_of(skus[1]);
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  const Millis arrive = t0 + Millis{40'000};
  h.send(arrive, RobotArrived{RobotId{0}, SiteId{static_cast<uint32_t>(site_of(skus[0]))}});
  h.world.picker_eta[0] = Millis{50'000};
  const auto out =
      h.send(arrive + Millis{60'000}, TimerFired{TimerKey{TimerKind::kDwellCheck, RobotId{0}}});
  EXPECT_EQ(only<LeaveStop>(out).picker_en_route, PickerId{0});
  // No other robot waits: the picker finishes its walk and stands by.
  EXPECT_EQ(only<StandBy>(out).picker, PickerId{0});
  EXPECT_EQ(h.ctl.picker(PickerId{0})->state, PickerState::kFinishingWalk);
  EXPECT_FALSE(h.ctl.task(PickerId{0}).has_value());
  // At the end of its walk it is idle.
  EXPECT_THAT(h.send(arrive + Millis{61'000}, PickerArrived{PickerId{0}}), IsEmpty());
  EXPECT_EQ(h.ctl.picker(PickerId{0})->state, PickerState::kIdle);
}

TEST(ControllerDwell, AStaleTimerIsIgnored) {
  Harness h;
  const auto skus = skus_at_distinct_sites(2);
  h.world.picker_site[0] = site_of(skus[0]);
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  const Millis arrive = t0 + Millis{40'000};
  h.send(arrive, RobotArrived{RobotId{0}, SiteId{static_cast<uint32_t>(site_of(skus[0]))}});
  const auto served = h.send(arrive + Millis{1'000}, PickerArrived{PickerId{0}});
  EXPECT_EQ(only<CancelTimer>(served).key.kind, TimerKind::kDwellCheck);
  EXPECT_EQ(only<StartPicking>(served).robot, RobotId{0});
  // Fired anyway (a live timer racing its cancel): nothing happens.
  EXPECT_THAT(
      h.send(arrive + Millis{60'000}, TimerFired{TimerKey{TimerKind::kDwellCheck, RobotId{0}}}),
      IsEmpty());
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kBeingPicked);
}

// --------------------------------------------------------------- pickers ----

// Two robots dwell, robot 1 arrived first but far from the picker; robot 0
// is next to it. A picker logging in goes to robot 1 under longest_waiting,
// to robot 0 under nearest.
uint32_t first_dispatch(PickerDispatch dispatch) {
  ControllerConfig config = test_config();
  config.dispatch = dispatch;
  config.totes_per_robot = 1;
  Harness h(config);
  const auto skus = skus_at_distinct_sites(4);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  h.send(t0, OrderReceived{make_order(0, {skus[0], skus[1]})});
  h.send(t0, OrderReceived{make_order(1, {skus[3], skus[2]})});
  h.induct(t0, 0);
  h.induct(t0 + Millis{20'000}, 1);
  h.send(t0 + Millis{40'000},
         RobotArrived{RobotId{1}, SiteId{static_cast<uint32_t>(site_of(skus[3]))}});
  h.send(t0 + Millis{50'000},
         RobotArrived{RobotId{0}, SiteId{static_cast<uint32_t>(site_of(skus[0]))}});
  EXPECT_EQ(h.ctl.waiting_robots(), 2u);
  h.world.picker_site[0] = site_of(skus[0]);
  const auto send = only<SendPicker>(h.send(t0 + Millis{55'000}, h.login(0, 0)));
  EXPECT_EQ(h.ctl.waiting_robots(), 1u);
  return send.robot.value;
}

TEST(ControllerPickers, AFreePickerGoesToTheLongestWaitingRobot) {
  EXPECT_EQ(first_dispatch(PickerDispatch::kLongestWaiting), 1u);
}

TEST(ControllerPickers, UnderNearestItGoesToTheNearestRobot) {
  EXPECT_EQ(first_dispatch(PickerDispatch::kNearest), 0u);
}

TEST(ControllerPickers, AnArrivingRobotGetsTheNearestIdlePicker) {
  Harness h;
  const auto skus = skus_at_distinct_sites(4);
  h.world.picker_site[0] = site_of(skus[3]);  // far
  h.world.picker_site[1] = site_of(skus[0]);  // at the stop
  h.send(t0, h.login(0, 0));
  h.send(t0, h.login(1, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, {skus[0], skus[1]})});
  h.induct(t0, 0);
  const auto out =
      h.send(t0 + Millis{30'000},
             RobotArrived{RobotId{0}, SiteId{static_cast<uint32_t>(site_of(skus[0]))}});
  EXPECT_EQ(only<SendPicker>(out).picker, PickerId{1});
}

// Pickers aware of their zone only, the aisles split into two zones.
ControllerConfig two_zones(ControllerConfig config) {
  config.awareness = PickerAwareness::kZone;
  config.zones = 2;
  return config;
}

TEST(ControllerPickers, ZonePickersServeOnlyTheirZone) {
  Harness h(two_zones(test_config()));
  const auto skus = skus_at_distinct_sites(4);  // aisles 1..4: zones 0, 0, 1, 1
  const SiteId first{static_cast<uint32_t>(site_of(skus[0]))};
  ASSERT_EQ(h.ctl.zones().zone_of_site(first), ZoneId{0});
  h.world.picker_site[0] = site_of(skus[0]);
  h.send(t0, h.login(0, 1));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, {skus[0], skus[3]})});
  h.induct(t0, 0);
  EXPECT_THAT(all_of<SendPicker>(h.send(t0 + Millis{30'000}, RobotArrived{RobotId{0}, first})),
              IsEmpty());
  // A zone-0 picker who logs in is sent.
  h.world.picker_site[1] = site_of(skus[3]);
  EXPECT_EQ(only<SendPicker>(h.send(t0 + Millis{31'000}, h.login(1, 0))).picker, PickerId{1});
  std::vector<Command> out;
  EXPECT_FALSE(h.try_send(t0 + Millis{32'000}, h.login(2, 2), out).ok());
}

ControllerConfig one_tote_config();  // below, with the stop tests

// A supervisor moves a picker to another zone: idle, it is sent at once to
// a robot waiting there; busy, it carries on with its task, and the new zone
// decides its next. Before, the server logged a busy picker out and in,
// which the controller refuses while it picks, and a picker people drive is
// seldom idle.
TEST(ControllerPickers, AZoneChangeAppliesAtOnceWhenIdleAndToTheNextTaskWhenBusy) {
  Harness h(two_zones(one_tote_config()));
  const auto skus = skus_at_distinct_sites(4);  // aisles 1..4: zones 0, 0, 1, 1
  const auto stop = [&](size_t i) { return SiteId{static_cast<uint32_t>(site_of(skus[i]))}; };
  h.world.picker_site[0] = site_of(skus[3]);
  h.send(t0, h.login(0, 1));
  for (uint32_t r = 0; r < 3; ++r) h.send(t0, RobotIdle{RobotId{r}});
  h.send(t0, OrderReceived{make_order(0, {skus[0]})});
  h.send(t0, OrderReceived{make_order(1, {skus[1]})});
  h.send(t0, OrderReceived{make_order(2, {skus[3]})});
  for (uint32_t r = 0; r < 3; ++r) h.induct(t0 + Millis{20'000 * r}, r);
  Millis t = t0 + Millis{90'000};
  EXPECT_THAT(all_of<SendPicker>(h.send(t, RobotArrived{RobotId{0}, stop(0)})), IsEmpty());
  // Idle in zone 1 while a zone-0 robot waits: moved to zone 0, it is sent.
  const SendPicker sent =
      only<SendPicker>(h.send(t += Millis{1'000}, PickerZoneChanged{PickerId{0}, ZoneId{0}}));
  EXPECT_EQ(sent.robot, RobotId{0});
  EXPECT_EQ(h.ctl.picker(PickerId{0})->zone, ZoneId{0});
  // Busy (walking to it): moved back to zone 1, it keeps its task.
  EXPECT_THAT(h.send(t += Millis{1'000}, PickerZoneChanged{PickerId{0}, ZoneId{1}}), IsEmpty());
  EXPECT_EQ(h.ctl.picker(PickerId{0})->state, PickerState::kWalking);
  EXPECT_EQ(h.ctl.picker(PickerId{0})->zone, ZoneId{1});
  // A zone-0 robot and then a zone-1 robot wait meanwhile; the task done,
  // its next is the zone-1 robot, though the zone-0 one waited longer.
  EXPECT_THAT(all_of<SendPicker>(h.send(t += Millis{1'000}, RobotArrived{RobotId{1}, stop(1)})),
              IsEmpty());
  EXPECT_THAT(all_of<SendPicker>(h.send(t += Millis{1'000}, RobotArrived{RobotId{2}, stop(3)})),
              IsEmpty());
  h.send(t += Millis{1'000}, PickerArrived{PickerId{0}});
  EXPECT_EQ(only<SendPicker>(h.send(t += Millis{9'000}, StopServed{PickerId{0}})).robot,
            RobotId{2});
  std::vector<Command> out;
  EXPECT_FALSE(h.try_send(t, PickerZoneChanged{PickerId{0}, ZoneId{2}}, out).ok());
  EXPECT_FALSE(h.try_send(t, PickerZoneChanged{PickerId{1}, ZoneId{0}}, out).ok());
}

TEST(ControllerPickers, AnUnseenRobotGetsAPickerAtTheVisibilityFallback) {
  ControllerConfig config = test_config();
  config.awareness = PickerAwareness::kVisibility;
  config.visibility_radius_m = 1.0;
  config.visibility_fallback = Millis{20'000};
  Harness h(config);
  const auto skus = skus_at_distinct_sites(4);
  h.world.picker_site[0] = site_of(skus[3]);
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, {skus[0], skus[1]})});
  h.induct(t0, 0);
  const Millis arrive = t0 + Millis{30'000};
  const auto arrival =
      h.send(arrive, RobotArrived{RobotId{0}, SiteId{static_cast<uint32_t>(site_of(skus[0]))}});
  EXPECT_THAT(all_of<SendPicker>(arrival), IsEmpty());
  const auto timers = all_of<SetTimer>(arrival);
  ASSERT_EQ(timers.size(), 2u);
  EXPECT_EQ(timers[1].key.kind, TimerKind::kVisibilityFallback);
  EXPECT_EQ(timers[1].at, arrive + Millis{20'000});
  EXPECT_EQ(only<SendPicker>(h.send(timers[1].at, TimerFired{timers[1].key})).picker, PickerId{0});
}

// A patrolling picker (sim/world.cpp) is reported at each look point: seen
// next to a robot it could not see before, it is sent to it there and then.
TEST(ControllerPickers, AnIdlePickerSeenNearAnUnseenRobotIsSentToIt) {
  ControllerConfig config = test_config();
  config.awareness = PickerAwareness::kVisibility;
  config.visibility_radius_m = 1.0;
  config.visibility_fallback = Millis{600'000};
  Harness h(config);
  const auto skus = skus_at_distinct_sites(4);
  h.world.picker_site[0] = site_of(skus[3]);
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, {skus[0], skus[1]})});
  h.induct(t0, 0);
  const SiteId stop{static_cast<uint32_t>(site_of(skus[0]))};
  EXPECT_THAT(all_of<SendPicker>(h.send(t0 + Millis{30'000}, RobotArrived{RobotId{0}, stop})),
              IsEmpty());
  // Seen somewhere else out of sight: still nobody sent.
  const SiteId elsewhere{static_cast<uint32_t>(site_of(skus[2]))};
  EXPECT_THAT(h.send(t0 + Millis{35'000}, PickerSeen{PickerId{0}, elsewhere}), IsEmpty());
  // Seen at the robot's stop: sent to it.
  const SendPicker sent =
      only<SendPicker>(h.send(t0 + Millis{40'000}, PickerSeen{PickerId{0}, stop}));
  EXPECT_EQ(sent.picker, PickerId{0});
  EXPECT_EQ(sent.robot, RobotId{0});
  EXPECT_EQ(h.ctl.picker(PickerId{0})->state, PickerState::kWalking);
}

TEST(ControllerPickers, APickerLoggingOutOnTheWayLeavesTheRobotToAnother) {
  Harness h;
  const auto skus = skus_at_distinct_sites(3);
  h.world.picker_site[0] = site_of(skus[0]);
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, {skus[0], skus[1]})});
  h.induct(t0, 0);
  EXPECT_EQ(only<SendPicker>(
                h.send(t0 + Millis{30'000},
                       RobotArrived{RobotId{0}, SiteId{static_cast<uint32_t>(site_of(skus[0]))}}))
                .picker,
            PickerId{0});
  EXPECT_THAT(h.send(t0 + Millis{31'000}, PickerLoggedOut{PickerId{0}}), IsEmpty());
  EXPECT_EQ(h.ctl.waiting_robots(), 1u);
  EXPECT_FALSE(h.ctl.robot(RobotId{0})->picker.has_value());
  h.world.picker_site[1] = site_of(skus[2]);
  EXPECT_EQ(only<SendPicker>(h.send(t0 + Millis{32'000}, h.login(1, 0))).picker, PickerId{1});
}

TEST(ControllerPickers, AnIdlePickerStandsWhereItWasLastSeen) {
  Harness h;
  const auto skus = skus_at_distinct_sites(4);
  h.world.picker_site[0] = site_of(skus[3]);
  h.world.picker_site[1] = site_of(skus[2]);
  h.send(t0, h.login(0, 0));
  h.send(t0, h.login(1, 0));
  // Picker 0 reports in next to the first stop: it is now the nearest.
  const SiteId first{static_cast<uint32_t>(site_of(skus[0]))};
  EXPECT_THAT(h.send(t0, PickerSeen{PickerId{0}, first}), IsEmpty());
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, {skus[0], skus[1]})});
  h.induct(t0, 0);
  const auto out = h.send(t0 + Millis{30'000}, RobotArrived{RobotId{0}, first});
  EXPECT_EQ(only<SendPicker>(out).picker, PickerId{0});
  // A walking picker's position is the world's to tell.
  std::vector<Command> refused;
  const Status st = h.try_send(t0 + Millis{31'000}, PickerSeen{PickerId{0}, first}, refused);
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.error().message, HasSubstr("expected idle"));
  // Logged in without a place: at the induction station.
  h.send(t0 + Millis{32'000}, PickerLoggedIn{PickerId{2}, ZoneId{0}, std::nullopt});
  EXPECT_EQ(h.ctl.picker(PickerId{2})->state, PickerState::kIdle);
}

// ------------------------------------------------------------ the stops ----

TEST(ControllerStops, AShortLineCompletesTheOrderWithOneShortLine) {
  Harness h;
  const auto skus = skus_at_distinct_sites(2);
  const SiteId a{static_cast<uint32_t>(site_of(skus[0]))},
      b{static_cast<uint32_t>(site_of(skus[1]))};
  h.world.picker_site[0] = a.value;
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  Millis t = t0 + Millis{30'000};
  h.send(t, RobotArrived{RobotId{0}, a});
  EXPECT_EQ(only<StartPicking>(h.send(t += Millis{5'000}, PickerArrived{PickerId{0}})).robot,
            RobotId{0});

  // The picker's task names the robot, the place and what to pick.
  const auto task = *h.ctl.task(PickerId{0});
  EXPECT_EQ(task.robot, RobotId{0});
  EXPECT_TRUE(task.at_robot);
  EXPECT_EQ(task.site, a);
  ASSERT_EQ(task.lines.size(), 1u);
  EXPECT_EQ(task.lines[0].sku, skus[0]);
  EXPECT_EQ(task.lines[0].quantity, 2);
  EXPECT_EQ(task.lines[0].external_id, "WMS-0");
  EXPECT_FALSE(task.lines[0].bin.empty());
  EXPECT_EQ(h.ctl.order(OrderId{0})->state, OrderState::kPicking);

  const auto picked = h.send(t += Millis{10'000}, LineConfirmed{PickerId{0}, task.lines[0].line});
  EXPECT_EQ(only<DriveTo>(picked).site, b);
  EXPECT_EQ(h.ctl.picker(PickerId{0})->state, PickerState::kIdle);

  h.world.picker_site[0] = a.value;
  h.send(t += Millis{20'000}, RobotArrived{RobotId{0}, b});
  h.send(t += Millis{20'000}, PickerArrived{PickerId{0}});
  const LineId second = h.ctl.task(PickerId{0})->lines.at(0).line;
  // Quantity 2 ordered, 1 found.
  std::vector<Command> out;
  EXPECT_FALSE(h.try_send(t, LineShort{PickerId{0}, second, 2}, out).ok());
  const auto to_packing =
      only<DriveTo>(h.send(t += Millis{5'000}, LineShort{PickerId{0}, second, 1}));
  EXPECT_EQ(to_packing.destination, Destination::kPacking);
  EXPECT_EQ(h.ctl.order(OrderId{0})->state, OrderState::kPicked);

  h.send(t += Millis{30'000}, RobotArrived{RobotId{0}, to_packing.site});
  EXPECT_EQ(only<DriveTo>(h.send(t += Millis{15'000}, RobotUnloaded{RobotId{0}})).destination,
            Destination::kInduction);
  const auto order = *h.ctl.order(OrderId{0});
  EXPECT_EQ(order.state, OrderState::kPacked);
  EXPECT_EQ(order.packed_at, t);
  ASSERT_EQ(order.lines.size(), 2u);
  EXPECT_EQ(order.lines[0].state, LineState::kPacked);
  EXPECT_EQ(order.lines[1].state, LineState::kShort);
  EXPECT_EQ(order.lines[1].picked_quantity, 1);
  // Back at induction with nothing queued: parked.
  EXPECT_EQ(
      only<Park>(h.send(t += Millis{30'000},
                        RobotArrived{RobotId{0},
                                     SiteId{static_cast<uint32_t>(test_site().induction_site())}}))
          .robot,
      RobotId{0});
}

// One tote per robot, robots 0 and 1 at stops of one-line orders, picker 0
// (the only one) picking at robot 0 while robot 1 waits: the time it is.
Millis picker_at_robot_0_while_robot_1_waits(Harness& h) {
  const auto skus = skus_at_distinct_sites(3);
  h.world.picker_site[0] = site_of(skus[0]);
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  h.send(t0, OrderReceived{make_order(0, {skus[0]})});
  h.send(t0, OrderReceived{make_order(1, {skus[2]})});
  h.induct(t0, 0);
  h.induct(t0 + Millis{20'000}, 1);
  Millis t = t0 + Millis{40'000};
  h.send(t, RobotArrived{RobotId{0}, SiteId{static_cast<uint32_t>(site_of(skus[0]))}});
  h.send(t, RobotArrived{RobotId{1}, SiteId{static_cast<uint32_t>(site_of(skus[2]))}});
  h.send(t += Millis{1'000}, PickerArrived{PickerId{0}});
  return t;
}

ControllerConfig one_tote_config() {
  ControllerConfig config = test_config();
  config.totes_per_robot = 1;
  return config;
}

TEST(ControllerStops, AServedStopFreesThePickerForTheNextWaitingRobot) {
  Harness h(one_tote_config());
  Millis t = picker_at_robot_0_while_robot_1_waits(h);
  const auto out = h.send(t += Millis{9'000}, StopServed{PickerId{0}});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(std::get<DriveTo>(out[0]).destination, Destination::kPacking);
  EXPECT_EQ(std::get<SendPicker>(out[1]).robot, RobotId{1});
  EXPECT_EQ(h.ctl.order(OrderId{0})->lines.at(0).state, LineState::kPicked);
}

// The same stop served by a picker who leaves with it: the robot goes on,
// the picker is logged out and sent to no robot, and the waiting robot
// waits on.
TEST(ControllerStops, APickerWhoLogsOutWithTheStopIsSentToNoRobot) {
  Harness h(one_tote_config());
  Millis t = picker_at_robot_0_while_robot_1_waits(h);
  const auto out = h.send(t += Millis{9'000}, StopServed{PickerId{0}, /*then_logs_out=*/true});
  EXPECT_EQ(only<DriveTo>(out).destination, Destination::kPacking);
  EXPECT_THAT(all_of<SendPicker>(out), IsEmpty());
  EXPECT_EQ(h.ctl.picker(PickerId{0})->state, PickerState::kLoggedOut);
  EXPECT_EQ(h.ctl.order(OrderId{0})->lines.at(0).state, LineState::kPicked);
  // Logged in again, it takes the robot that waited.
  EXPECT_EQ(only<SendPicker>(h.send(t += Millis{1'000}, h.login(0, 0))).robot, RobotId{1});
}

TEST(ControllerStops, ARobotThatLeftByItselfGoesOnAndItsStopGoesLast) {
  Harness h;
  const auto skus = skus_at_distinct_sites(3);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  const SiteId a{static_cast<uint32_t>(site_of(skus[0]))};
  h.send(t0 + Millis{30'000}, RobotArrived{RobotId{0}, a});
  const auto out = h.send(t0 + Millis{40'000}, RobotLeft{RobotId{0}});
  EXPECT_EQ(only<CancelTimer>(out).key.kind, TimerKind::kDwellCheck);
  EXPECT_THAT(all_of<LeaveStop>(out), IsEmpty());  // it already left
  EXPECT_EQ(only<DriveTo>(out).site.value, site_of(skus[1]));
  EXPECT_EQ(h.ctl.robot(RobotId{0})->stops.back(), a);
}

// ------------------------------------------------------------- refusals ----

TEST(ControllerRefusals, AnEventThatDoesNotFitChangesNothing) {
  Harness h;
  const auto skus = skus_at_distinct_sites(2);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  std::vector<Command> out{StandBy{PickerId{7}}};  // kept: handle() only appends
  const SiteId wrong{static_cast<uint32_t>(site_of(skus[1]))};
  const Status st = h.try_send(t0 + Millis{30'000}, RobotArrived{RobotId{0}, wrong}, out);
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.error().message, HasSubstr("where it was sent"));
  EXPECT_EQ(out.size(), 1u);
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kDrivingToStop);
  EXPECT_EQ(h.ctl.now(), t0 + Millis{15'000});

  // Time never goes back.
  const Status back = h.try_send(t0, InductionDone{RobotId{0}}, out);
  ASSERT_FALSE(back.ok());
  EXPECT_THAT(back.error().message, HasSubstr("time went back"));
  // An unknown robot is named.
  const Status unknown = h.try_send(t0 + Millis{30'000}, InductionDone{RobotId{5}}, out);
  ASSERT_FALSE(unknown.ok());
  EXPECT_THAT(unknown.error().message, HasSubstr("robot 5 is unknown"));
  ControllerConfig bad = test_config();
  bad.totes_per_robot = 0;
  const auto created = Controller::create(test_site(), bad, h.world);
  ASSERT_FALSE(created.ok());
  EXPECT_THAT(created.error().message, HasSubstr("totes_per_robot"));
}

// --------------------------------------------------------- out of service ----

SiteId site_id(const std::string& sku) { return SiteId{static_cast<uint32_t>(site_of(sku))}; }

// Order 0 has a unit in robot 0's totes when it goes out: it stays on robot
// 0, and its open line waits for it (another robot would fill another tote
// for the same order). Order 1, nothing picked, goes to robot 1 at once,
// ahead of an order received after it. Back in service, robot 0 drives from
// where it stands to the open line, then packs order 0.
TEST(ControllerOutOfService, AnOrderWithAUnitPickedWaitsForItsRobotAndTheOthersGoToAnother) {
  ControllerConfig config = test_config();
  config.totes_per_robot = 2;
  Harness h(config);
  const auto skus = skus_at_distinct_sites(3);
  const SiteId a = site_id(skus[0]), b = site_id(skus[1]), c = site_id(skus[2]);
  h.world.picker_site[0] = a.value;
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  EXPECT_EQ(
      only<QueueForInduction>(h.send(t0, OrderReceived{make_order(0, {skus[0], skus[1]})})).robot,
      RobotId{0});
  h.send(t0, OrderReceived{make_order(1, {skus[1]})});
  EXPECT_EQ(only<DriveTo>(h.induct(t0, 0)).site, a);
  // Received after robot 0 took its set: order 1 is re-queued ahead of it.
  h.send(t0 + Millis{15'000}, OrderReceived{make_order(2, {skus[2]})});
  Millis t = t0 + Millis{30'000};
  h.send(t, RobotArrived{RobotId{0}, a});
  h.send(t += Millis{5'000}, PickerArrived{PickerId{0}});
  const LineId first = h.ctl.task(PickerId{0})->lines.at(0).line;
  EXPECT_EQ(only<DriveTo>(h.send(t += Millis{5'000}, LineConfirmed{PickerId{0}, first})).site, b);

  // On its way to b, robot 0 is gone.
  const auto out = h.send(t += Millis{3'000}, RobotOutOfService{RobotId{0}});
  EXPECT_EQ(only<RobotTakenOut>(out).robot, RobotId{0});
  EXPECT_THAT(ids(only<RobotTakenOut>(out).requeued), ElementsAre(1u));
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kOutOfService);
  EXPECT_THAT(ids(h.ctl.robot(RobotId{0})->orders), ElementsAre(0u));
  const auto kept = *h.ctl.order(OrderId{0});
  EXPECT_EQ(kept.robot, RobotId{0});
  EXPECT_EQ(kept.lines[0].state, LineState::kPicked);
  EXPECT_EQ(kept.lines[1].state, LineState::kAssigned);
  const auto requeued = *h.ctl.order(OrderId{1});
  EXPECT_EQ(requeued.state, OrderState::kQueued);
  EXPECT_FALSE(requeued.robot.has_value());
  EXPECT_EQ(h.ctl.counters().orders_requeued, 1u);
  // Its reports are refused meanwhile, naming its state.
  std::vector<Command> refused;
  const Status late = h.try_send(t, RobotArrived{RobotId{0}, b}, refused);
  ASSERT_FALSE(late.ok());
  EXPECT_THAT(late.error().message, HasSubstr("out_of_service"));
  EXPECT_THAT(refused, IsEmpty());

  // Robot 1 takes orders 1 and 2, never order 0.
  EXPECT_THAT(loaded(h, h.send(t, RobotAtInduction{RobotId{1}})), ElementsAre(1u, 2u));

  // Back in service at c: from there to order 0's open line at b, then to
  // packing with it.
  EXPECT_EQ(only<DriveTo>(h.send(t += Millis{60'000}, RobotBackInService{RobotId{0}, c})).site, b);
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kDrivingToStop);
  h.world.picker_site[0] = b.value;
  h.send(t += Millis{30'000}, RobotArrived{RobotId{0}, b});
  h.send(t += Millis{5'000}, PickerArrived{PickerId{0}});
  const auto task = *h.ctl.task(PickerId{0});
  ASSERT_EQ(task.robot, RobotId{0});
  ASSERT_EQ(task.lines.size(), 1u);
  EXPECT_EQ(task.lines[0].order, OrderId{0});
  const auto to_packing =
      only<DriveTo>(h.send(t += Millis{5'000}, LineConfirmed{PickerId{0}, task.lines[0].line}));
  EXPECT_EQ(to_packing.destination, Destination::kPacking);
  h.send(t += Millis{30'000}, RobotArrived{RobotId{0}, to_packing.site});
  h.send(t += Millis{15'000}, RobotUnloaded{RobotId{0}});
  const auto packed = *h.ctl.order(OrderId{0});
  EXPECT_EQ(packed.state, OrderState::kPacked);
  EXPECT_EQ(packed.lines[0].state, LineState::kPacked);
  EXPECT_EQ(packed.lines[1].state, LineState::kPacked);
}

// Robot 0 skips a, has b picked, and is taken out on its way to c. Back in
// service it rebuilds its tour (a, then c, as given) from the open lines,
// which keep a's skip: a is not skipped a second time (max_skips_per_item
// 1), so no dwell check is set there; it waits until served.
TEST(ControllerOutOfService, AStopSkippedBeforeStaysSkippedWhenItsRobotIsBack) {
  Harness h;
  const auto skus = skus_at_distinct_sites(3);
  const SiteId a = site_id(skus[0]), b = site_id(skus[1]), c = site_id(skus[2]);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  EXPECT_EQ(only<DriveTo>(h.induct(t0, 0)).site, a);
  Millis t = t0 + Millis{40'000};
  const auto check = only<SetTimer>(h.send(t, RobotArrived{RobotId{0}, a}));
  EXPECT_EQ(only<DriveTo>(h.send(t = check.at, TimerFired{check.key})).site, b);
  h.world.picker_site[0] = b.value;
  h.send(t, h.login(0, 0));
  h.send(t += Millis{30'000}, RobotArrived{RobotId{0}, b});
  h.send(t += Millis{1'000}, PickerArrived{PickerId{0}});
  const LineId at_b = h.ctl.task(PickerId{0})->lines.at(0).line;
  EXPECT_EQ(only<DriveTo>(h.send(t += Millis{5'000}, LineConfirmed{PickerId{0}, at_b})).site, c);
  h.send(t, PickerLoggedOut{PickerId{0}});
  EXPECT_THAT(only<RobotTakenOut>(h.send(t += Millis{3'000}, RobotOutOfService{RobotId{0}})).kept,
              testing::SizeIs(1));
  EXPECT_EQ(only<DriveTo>(h.send(t += Millis{60'000}, RobotBackInService{RobotId{0}, c})).site, a);
  EXPECT_EQ(h.ctl.current_stop(RobotId{0})->times_skipped, 1);
  EXPECT_THAT(all_of<SetTimer>(h.send(t += Millis{30'000}, RobotArrived{RobotId{0}, a})),
              IsEmpty());
}

// An order requeued from a robot taken out goes to another robot with a new
// tour: the skips of the first tour do not follow it.
TEST(ControllerOutOfService, ARequeuedOrderStartsWithNoSkips) {
  Harness h;
  const auto skus = skus_at_distinct_sites(2);
  const SiteId a = site_id(skus[0]), b = site_id(skus[1]);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  Millis t = t0 + Millis{40'000};
  const auto check = only<SetTimer>(h.send(t, RobotArrived{RobotId{0}, a}));
  EXPECT_EQ(only<DriveTo>(h.send(t = check.at, TimerFired{check.key})).site, b);
  EXPECT_THAT(
      ids(only<RobotTakenOut>(h.send(t += Millis{3'000}, RobotOutOfService{RobotId{0}})).requeued),
      ElementsAre(0u));
  h.send(t, RobotIdle{RobotId{1}});
  EXPECT_EQ(only<DriveTo>(h.induct(t, 1)).site, a);
  EXPECT_EQ(h.ctl.current_stop(RobotId{1})->times_skipped, 0);
  const auto arrival = h.send(t += Millis{60'000}, RobotArrived{RobotId{1}, a});
  EXPECT_EQ(only<SetTimer>(arrival).at, t + Millis{60'000});
}

// A robot that never comes back must not hold its orders for ever. While it
// is in service an order on it cannot be cancelled; once it is out, an order
// it keeps (a unit in its totes) can, and leaves it: back in service, the
// robot has nothing left to serve or pack and returns to induction.
TEST(ControllerOutOfService, AnOrderARobotOutOfServiceKeepsMayBeCancelled) {
  Harness h;
  const auto skus = skus_at_distinct_sites(2);
  const SiteId a = site_id(skus[0]), b = site_id(skus[1]);
  h.world.picker_site[0] = a.value;
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  EXPECT_EQ(only<DriveTo>(h.induct(t0, 0)).site, a);
  Millis t = t0 + Millis{30'000};
  h.send(t, RobotArrived{RobotId{0}, a});
  h.send(t += Millis{5'000}, PickerArrived{PickerId{0}});
  const LineId first = h.ctl.task(PickerId{0})->lines.at(0).line;
  EXPECT_EQ(only<DriveTo>(h.send(t += Millis{5'000}, LineConfirmed{PickerId{0}, first})).site, b);
  std::vector<Command> out;
  const Status on_tour = h.try_send(t, OrderCancelled{OrderId{0}}, out);
  ASSERT_FALSE(on_tour.ok());
  EXPECT_THAT(on_tour.error().message, HasSubstr("on robot 0 (driving_to_stop)"));
  EXPECT_THAT(on_tour.error().message, HasSubstr("held by a robot out of service"));
  EXPECT_THAT(out, IsEmpty());

  EXPECT_THAT(
      ids(only<RobotTakenOut>(h.send(t += Millis{3'000}, RobotOutOfService{RobotId{0}})).kept),
      ElementsAre(0u));
  const Status cancel = h.try_send(t += Millis{1'000}, OrderCancelled{OrderId{0}}, out);
  ASSERT_TRUE(cancel.ok()) << cancel.error().message;
  EXPECT_THAT(out, IsEmpty());
  EXPECT_EQ(h.ctl.order(OrderId{0})->state, OrderState::kCancelled);
  EXPECT_THAT(h.ctl.robot(RobotId{0})->orders, IsEmpty());
  // The unit picked at a is still in its tote.
  EXPECT_THAT(h.ctl.robot(RobotId{0})->cancelled_aboard, ElementsAre(OrderId{0}));
  // Cancelled once: a second cancel is refused.
  EXPECT_FALSE(h.try_send(t, OrderCancelled{OrderId{0}}, out).ok());
  // Back in service it takes that unit to packing, not to the next order set.
  const auto back = only<DriveTo>(h.send(t += Millis{60'000}, RobotBackInService{RobotId{0}, b}));
  EXPECT_EQ(back.destination, Destination::kPacking);
  h.send(t += Millis{30'000}, RobotArrived{RobotId{0}, back.site});
  EXPECT_THAT(h.ctl.robot(RobotId{0})->cancelled_aboard, ElementsAre(OrderId{0}));
  const auto home = only<DriveTo>(h.send(t += Millis{15'000}, RobotUnloaded{RobotId{0}}));
  EXPECT_EQ(home.destination, Destination::kInduction);
  EXPECT_THAT(h.ctl.robot(RobotId{0})->cancelled_aboard, IsEmpty());
  EXPECT_EQ(h.ctl.order(OrderId{0})->state, OrderState::kCancelled) << "unloaded, not packed";
}

// After a restart, an order whose units are in a robot's totes is queued for
// that robot alone. If the robot is out of service, the order can be
// cancelled, and nobody is called for it any more.
TEST(ControllerOutOfService, AnOrderQueuedForARobotOutOfServiceMayBeCancelled) {
  Harness h;
  const auto skus = skus_at_distinct_sites(1);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  EXPECT_EQ(
      only<QueueForInduction>(h.send(t0, OrderReceived{make_order(0, skus), RobotId{1}})).robot,
      RobotId{1});
  std::vector<Command> out;
  const Status coming = h.try_send(t0, OrderCancelled{OrderId{0}}, out);
  ASSERT_FALSE(coming.ok());
  EXPECT_THAT(coming.error().message,
              HasSubstr("queued for robot 1, which holds units of it in its totes and is "
                        "queued_for_induction"));
  // Robot 0, parked, is not called for it: the order waits for robot 1.
  EXPECT_THAT(all_of<QueueForInduction>(h.send(t0 + Millis{1'000}, RobotOutOfService{RobotId{1}})),
              IsEmpty());
  ASSERT_EQ(h.ctl.robot(RobotId{1})->state, RobotState::kOutOfService);
  EXPECT_EQ(h.ctl.queued_orders(), 1u);
  ASSERT_TRUE(h.try_send(t0 + Millis{2'000}, OrderCancelled{OrderId{0}}, out).ok());
  EXPECT_EQ(h.ctl.order(OrderId{0})->state, OrderState::kCancelled);
  EXPECT_EQ(h.ctl.queued_orders(), 0u);
  // Its totes hold units of it (why it was robot 1's alone): back in
  // service, robot 1 unloads them at packing, then parks, with no order of
  // its own any more.
  EXPECT_THAT(h.ctl.robot(RobotId{1})->cancelled_aboard, ElementsAre(OrderId{0}));
  const auto back =
      only<DriveTo>(h.send(t0 + Millis{3'000}, RobotBackInService{RobotId{1}, std::nullopt}));
  EXPECT_EQ(back.destination, Destination::kPacking);
  h.send(t0 + Millis{20'000}, RobotArrived{RobotId{1}, back.site});
  const auto home = only<DriveTo>(h.send(t0 + Millis{30'000}, RobotUnloaded{RobotId{1}}));
  EXPECT_EQ(home.destination, Destination::kInduction);
  const auto arrived = h.send(t0 + Millis{50'000}, RobotArrived{RobotId{1}, home.site});
  EXPECT_EQ(only<Park>(arrived).robot, RobotId{1});
  EXPECT_EQ(h.ctl.robot(RobotId{1})->state, RobotState::kParked);
  EXPECT_THAT(h.ctl.robot(RobotId{1})->cancelled_aboard, IsEmpty());
}

// Robot 1 holds units of two recovered orders (reserved for it by a restart)
// and loses its link; one of them is cancelled. Back in service it goes to
// induction for the other, not to packing first: the tour of that order
// ends at packing, where the cancelled order's units come off too.
TEST(ControllerOutOfService, CancelledUnitsAboardRideWithTheOrdersItStillHasToTake) {
  ControllerConfig config = test_config();
  config.totes_per_robot = 2;
  Harness h(config);
  const auto skus = skus_at_distinct_sites(2);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  h.send(t0, OrderReceived{make_order(0, {skus[0]}), RobotId{1}});
  h.send(t0, OrderReceived{make_order(1, {skus[1]}), RobotId{1}});
  h.send(t0 + Millis{1'000}, RobotOutOfService{RobotId{1}});
  std::vector<Command> out;
  ASSERT_TRUE(h.try_send(t0 + Millis{2'000}, OrderCancelled{OrderId{0}}, out).ok());
  EXPECT_THAT(h.ctl.robot(RobotId{1})->cancelled_aboard, ElementsAre(OrderId{0}));
  const auto back =
      only<DriveTo>(h.send(t0 + Millis{3'000}, RobotBackInService{RobotId{1}, std::nullopt}));
  ASSERT_EQ(back.destination, Destination::kInduction);
  h.send(t0 + Millis{20'000}, RobotArrived{RobotId{1}, back.site});
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{21'000}, RobotAtInduction{RobotId{1}})),
              ElementsAre(1u));
  EXPECT_THAT(h.ctl.robot(RobotId{1})->cancelled_aboard, ElementsAre(OrderId{0}));
  Millis t = t0 + Millis{36'000};
  const auto to_stop = only<DriveTo>(h.send(t, InductionDone{RobotId{1}}));
  EXPECT_EQ(to_stop.destination, Destination::kStop);
  h.world.picker_site[0] = to_stop.site.value;
  h.send(t, h.login(0, 0));
  h.send(t += Millis{20'000}, RobotArrived{RobotId{1}, to_stop.site});
  h.send(t += Millis{1'000}, PickerArrived{PickerId{0}});
  ASSERT_TRUE(h.ctl.task(PickerId{0}));
  const LineId line = h.ctl.task(PickerId{0})->lines.at(0).line;
  const auto to_packing =
      only<DriveTo>(h.send(t += Millis{5'000}, LineConfirmed{PickerId{0}, line}));
  EXPECT_EQ(to_packing.destination, Destination::kPacking);
  h.send(t += Millis{20'000}, RobotArrived{RobotId{1}, to_packing.site});
  h.send(t += Millis{15'000}, RobotUnloaded{RobotId{1}});
  EXPECT_EQ(h.ctl.order(OrderId{1})->state, OrderState::kPacked);
  EXPECT_THAT(h.ctl.robot(RobotId{1})->cancelled_aboard, IsEmpty());
}

// A restart hands over the units of cancelled orders on robots (orders the
// controller never had); each fills a tote until it is unloaded. Robot 1,
// parked with nothing else, drives to packing at once though an order
// waits; robot 2 has an order of its own (reserved by the same restart) and
// goes for it, taking one queue order fewer, its tour ending at packing;
// robot 0, out of service, keeps them until it is back. A robot on its way
// to induction takes them along, and only as many queue orders as it has
// free totes.
TEST(ControllerOutOfService, CancelledUnitsARestartFindsOnARobotFillTotesUntilUnloaded) {
  ControllerConfig config = test_config();
  config.totes_per_robot = 2;
  Harness h(config);
  const auto skus = skus_at_distinct_sites(3);
  for (uint32_t r = 0; r < 3; ++r) h.send(t0, RobotIdle{RobotId{r}});
  h.send(t0, RobotOutOfService{RobotId{0}});
  std::vector<Command> out;
  const auto refused = [&](Millis at, const Event& e, const std::string& expected) {
    out.clear();
    const Status st = h.try_send(at, e, out);
    ASSERT_FALSE(st.ok()) << expected;
    EXPECT_THAT(st.error().message, HasSubstr(expected));
    EXPECT_THAT(out, IsEmpty());
  };
  refused(t0, CancelledUnitsAboard{RobotId{7}, {OrderId{50}}}, "robot 7 is unknown");
  refused(t0, CancelledUnitsAboard{RobotId{1}, {}}, "expected at least one order");
  h.send(t0, OrderReceived{make_order(0, {skus[0]}), RobotId{2}});  // robot 2 is called for it
  ASSERT_EQ(h.ctl.robot(RobotId{2})->state, RobotState::kQueuedForInduction);

  EXPECT_THAT(h.send(t0, CancelledUnitsAboard{RobotId{0}, {OrderId{40}}}), IsEmpty());
  EXPECT_THAT(h.send(t0, CancelledUnitsAboard{RobotId{2}, {OrderId{42}}}), IsEmpty())
      << "its own order's tour ends at packing";
  const auto to_packing =
      only<DriveTo>(h.send(t0, CancelledUnitsAboard{RobotId{1}, {OrderId{41}, OrderId{43}}}));
  EXPECT_EQ(to_packing.robot, RobotId{1});
  EXPECT_EQ(to_packing.destination, Destination::kPacking);
  EXPECT_THAT(h.ctl.robot(RobotId{1})->cancelled_aboard, ElementsAre(OrderId{41}, OrderId{43}));
  EXPECT_EQ(h.ctl.robot(RobotId{1})->state, RobotState::kDrivingToPacking);
  // Two queue orders call nobody: no robot is parked.
  EXPECT_THAT(h.send(t0 + Millis{1'000}, OrderReceived{make_order(1, {skus[1]})}), IsEmpty());
  EXPECT_THAT(h.send(t0 + Millis{1'000}, OrderReceived{make_order(2, {skus[2]})}), IsEmpty());
  refused(t0 + Millis{1'000}, CancelledUnitsAboard{RobotId{2}, {OrderId{42}}},
          "robot 2: order 42 is named twice");
  refused(t0 + Millis{1'000}, CancelledUnitsAboard{RobotId{2}, {OrderId{45}, OrderId{45}}},
          "robot 2: order 45 is named twice");
  refused(t0 + Millis{1'000}, CancelledUnitsAboard{RobotId{2}, {OrderId{1}}},
          "order 1 ('WMS-1') is queued: expected a cancelled order");
  refused(t0 + Millis{1'000}, CancelledUnitsAboard{RobotId{1}, {OrderId{44}}},
          "robot 1 is driving_to_packing: expected it parked, out of service with no order set");
  // Robot 2's totes: its own order and the cancelled one's. No queue order.
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{2'000}, RobotAtInduction{RobotId{2}})), ElementsAre(0u));
  EXPECT_EQ(h.ctl.queued_orders(), 2u);

  h.send(t0 + Millis{20'000}, RobotArrived{RobotId{1}, to_packing.site});
  const auto to_induction = only<DriveTo>(h.send(t0 + Millis{35'000}, RobotUnloaded{RobotId{1}}));
  EXPECT_EQ(to_induction.destination, Destination::kInduction);
  EXPECT_THAT(h.ctl.robot(RobotId{1})->cancelled_aboard, IsEmpty());
  // On its way to induction: taken along, one tote filled.
  EXPECT_THAT(h.send(t0 + Millis{36'000}, CancelledUnitsAboard{RobotId{1}, {OrderId{46}}}),
              IsEmpty());
  EXPECT_EQ(only<QueueForInduction>(
                h.send(t0 + Millis{50'000}, RobotArrived{RobotId{1}, to_induction.site}))
                .robot,
            RobotId{1});
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{51'000}, RobotAtInduction{RobotId{1}})), ElementsAre(1u))
      << "one free tote, one order";
  EXPECT_EQ(h.ctl.queued_orders(), 1u);
  EXPECT_THAT(h.ctl.robot(RobotId{2})->cancelled_aboard, ElementsAre(OrderId{42}));
  EXPECT_THAT(h.ctl.robot(RobotId{0})->cancelled_aboard, ElementsAre(OrderId{40}));
  // Back in service with nothing else aboard: to packing, not for order 2.
  EXPECT_EQ(only<DriveTo>(h.send(t0 + Millis{52'000}, RobotBackInService{RobotId{0}, std::nullopt}))
                .destination,
            Destination::kPacking);
}

// With every tote filled by units of cancelled orders, a robot called to
// induction takes nothing: it goes to packing to unload them, and one that
// finds no work on arriving at induction does too.
TEST(ControllerOutOfService, ARobotWhoseTotesAllHoldCancelledUnitsUnloadsThemFirst) {
  ControllerConfig config = test_config();
  config.totes_per_robot = 1;
  Harness h(config);
  const auto skus = skus_at_distinct_sites(1);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, {skus[0]})});
  ASSERT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kQueuedForInduction);
  EXPECT_THAT(h.send(t0, CancelledUnitsAboard{RobotId{0}, {OrderId{9}}}), IsEmpty());
  const auto to_packing = only<DriveTo>(h.send(t0 + Millis{1'000}, RobotAtInduction{RobotId{0}}));
  EXPECT_EQ(to_packing.destination, Destination::kPacking);
  EXPECT_EQ(h.ctl.queued_orders(), 1u) << "the order waits";
  h.send(t0 + Millis{20'000}, RobotArrived{RobotId{0}, to_packing.site});
  const auto back = only<DriveTo>(h.send(t0 + Millis{35'000}, RobotUnloaded{RobotId{0}}));
  EXPECT_EQ(back.destination, Destination::kInduction);
  EXPECT_EQ(
      only<QueueForInduction>(h.send(t0 + Millis{50'000}, RobotArrived{RobotId{0}, back.site}))
          .robot,
      RobotId{0});
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{51'000}, RobotAtInduction{RobotId{0}})),
              ElementsAre(0u));
  std::vector<Command> out;
  const Status loaded_already =
      h.try_send(t0 + Millis{52'000}, CancelledUnitsAboard{RobotId{0}, {OrderId{10}}}, out);
  ASSERT_FALSE(loaded_already.ok());
  EXPECT_THAT(loaded_already.error().message, HasSubstr("robot 0 is inducting with an order set"));
}

// A robot called to induction whose totes all hold cancelled units takes no
// order: the orders it was called for call the next parked robot at once.
TEST(ControllerOutOfService, OrdersARobotFullOfCancelledUnitsCannotTakeCallAnother) {
  ControllerConfig config = test_config();
  config.totes_per_robot = 2;
  Harness h(config);
  const auto skus = skus_at_distinct_sites(2);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  EXPECT_EQ(only<QueueForInduction>(h.send(t0, OrderReceived{make_order(0, {skus[0]})})).robot,
            RobotId{0});
  EXPECT_THAT(h.send(t0, CancelledUnitsAboard{RobotId{0}, {OrderId{8}, OrderId{9}}}), IsEmpty());
  EXPECT_THAT(h.send(t0, OrderReceived{make_order(1, {skus[1]})}), IsEmpty())
      << "robot 0 was called for a full set";
  const auto at_induction = h.send(t0 + Millis{1'000}, RobotAtInduction{RobotId{0}});
  EXPECT_EQ(only<DriveTo>(at_induction).destination, Destination::kPacking);
  EXPECT_EQ(only<QueueForInduction>(at_induction).robot, RobotId{1});
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{2'000}, RobotAtInduction{RobotId{1}})),
              ElementsAre(0u, 1u));
}

// A robot on its way to induction with units of a cancelled order, and no
// order waiting when it arrives: to packing, not parked with them.
TEST(ControllerOutOfService, ARobotArrivingAtInductionWithCancelledUnitsAndNoWorkUnloadsThem) {
  Harness h(test_config());
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotOutOfService{RobotId{0}});
  const auto to_induction =
      only<DriveTo>(h.send(t0 + Millis{1'000}, RobotBackInService{RobotId{0}, std::nullopt}));
  ASSERT_EQ(to_induction.destination, Destination::kInduction);
  EXPECT_THAT(h.send(t0 + Millis{2'000}, CancelledUnitsAboard{RobotId{0}, {OrderId{7}}}),
              IsEmpty());
  const auto to_packing =
      only<DriveTo>(h.send(t0 + Millis{20'000}, RobotArrived{RobotId{0}, to_induction.site}));
  EXPECT_EQ(to_packing.destination, Destination::kPacking);
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kDrivingToPacking);
  h.send(t0 + Millis{40'000}, RobotArrived{RobotId{0}, to_packing.site});
  h.send(t0 + Millis{55'000}, RobotUnloaded{RobotId{0}});
  EXPECT_THAT(h.ctl.robot(RobotId{0})->cancelled_aboard, IsEmpty());
}

// An order for one robot (a restart recovering the orders whose units are in
// that robot's totes) is that robot's alone: the robot is called for it even
// when it is not the longest parked, takes it first at induction, and nobody
// may cancel it; an order with no open line left rides to packing.
TEST(ControllerOutOfService, AnOrderForOneRobotIsOnlyItsAndComesFirst) {
  ControllerConfig config = test_config();
  config.totes_per_robot = 2;
  Harness h(config);
  const auto skus = skus_at_distinct_sites(2);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  std::vector<Command> refused;
  const Status unknown =
      h.try_send(t0, OrderReceived{make_order(0, {skus[0]}), RobotId{7}}, refused);
  ASSERT_FALSE(unknown.ok());
  EXPECT_THAT(unknown.error().message, HasSubstr("robot 7 is unknown"));
  EXPECT_THAT(refused, IsEmpty());
  // Robot 1 is called for its own order; robot 0, parked first, is not.
  EXPECT_EQ(only<QueueForInduction>(h.send(t0, OrderReceived{make_order(0, {skus[0]}), RobotId{1}}))
                .robot,
            RobotId{1});
  EXPECT_EQ(h.ctl.queued_orders(), 1u);
  EXPECT_EQ(h.ctl.order(OrderId{0})->robot, RobotId{1});
  const Status cancel = h.try_send(t0, OrderCancelled{OrderId{0}}, refused);
  ASSERT_FALSE(cancel.ok());
  EXPECT_THAT(cancel.error().message, HasSubstr("queued for robot 1, which holds units of it"));
  // Another order: robot 1, already coming with a tote to spare, will take
  // it after its own, so robot 0 is not called.
  EXPECT_THAT(all_of<QueueForInduction>(h.send(t0, OrderReceived{make_order(1, {skus[1]})})),
              IsEmpty());
  // A third: robot 1's own order takes one of its two totes, so robot 0 is.
  EXPECT_EQ(only<QueueForInduction>(h.send(t0, OrderReceived{make_order(2, {skus[0]})})).robot,
            RobotId{0});
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{1'000}, RobotAtInduction{RobotId{1}})),
              ElementsAre(0u, 1u));
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{2'000}, RobotAtInduction{RobotId{0}})), ElementsAre(2u));
  EXPECT_EQ(h.ctl.queued_orders(), 0u);

  // Robot 1 loses its link before it picks anything: the order it recovered
  // holds units from before, so it stays on robot 1, never re-queued.
  h.send(t0 + Millis{16'000}, InductionDone{RobotId{1}});
  const auto out = h.send(t0 + Millis{20'000}, RobotOutOfService{RobotId{1}});
  EXPECT_THAT(ids(only<RobotTakenOut>(out).requeued), ElementsAre(1u));
  EXPECT_THAT(ids(h.ctl.robot(RobotId{1})->orders), ElementsAre(0u));
}

// An order for one robot with no open line (every line picked before the
// restart): the robot inducts it and drives straight to packing.
TEST(ControllerOutOfService, AnOrderForOneRobotWithNoOpenLineRidesToPacking) {
  Harness h;
  h.send(t0, RobotIdle{RobotId{0}});
  const auto called = h.send(t0, OrderReceived{make_order(0, {}), RobotId{0}});
  EXPECT_EQ(only<QueueForInduction>(called).robot, RobotId{0});
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{1'000}, RobotAtInduction{RobotId{0}})), ElementsAre(0u));
  const auto set_off = h.send(t0 + Millis{16'000}, InductionDone{RobotId{0}});
  EXPECT_EQ(only<DriveTo>(set_off).destination, Destination::kPacking);
}

// Out with nothing picked: its order goes to another robot, and back in
// service it drives to induction.
TEST(ControllerOutOfService, ARobotWithNothingPickedGivesItsOrdersBack) {
  ControllerConfig config = test_config();
  config.totes_per_robot = 1;
  Harness h(config);
  const auto skus = skus_at_distinct_sites(2);
  const SiteId b = site_id(skus[1]);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  Millis t = t0 + Millis{20'000};
  EXPECT_THAT(ids(only<RobotTakenOut>(h.send(t, RobotOutOfService{RobotId{0}})).requeued),
              ElementsAre(0u));
  EXPECT_THAT(h.ctl.robot(RobotId{0})->orders, IsEmpty());
  EXPECT_THAT(loaded(h, h.send(t, RobotAtInduction{RobotId{1}})), ElementsAre(0u));
  const auto back = only<DriveTo>(h.send(t += Millis{1'000}, RobotBackInService{RobotId{0}, b}));
  EXPECT_EQ(back.destination, Destination::kInduction);
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kDrivingToInduction);
}

TEST(ControllerOutOfService, ThePickerWalkingToItIsSentElsewhere) {
  Harness h;
  const auto skus = skus_at_distinct_sites(2);
  const SiteId a = site_id(skus[0]);
  h.world.picker_site[0] = site_id(skus[1]).value;
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  const Millis t = t0 + Millis{30'000};
  EXPECT_EQ(only<SendPicker>(h.send(t, RobotArrived{RobotId{0}, a})).robot, RobotId{0});
  const auto out = h.send(t + Millis{2'000}, RobotOutOfService{RobotId{0}});
  // Its dwell timer goes, the order is re-queued, the picker stands by.
  EXPECT_EQ(only<CancelTimer>(out).key.robot, RobotId{0});
  EXPECT_THAT(ids(only<RobotTakenOut>(out).requeued), ElementsAre(0u));
  EXPECT_EQ(only<StandBy>(out).picker, PickerId{0});
  EXPECT_EQ(h.ctl.picker(PickerId{0})->state, PickerState::kFinishingWalk);
  EXPECT_EQ(h.ctl.waiting_robots(), 0u);
  // No robot in service is parked: nobody is called for the order.
  EXPECT_THAT(all_of<QueueForInduction>(out), IsEmpty());
  EXPECT_EQ(h.ctl.queued_orders(), 1u);
  // A second report is refused.
  std::vector<Command> refused;
  EXPECT_FALSE(h.try_send(t + Millis{3'000}, RobotOutOfService{RobotId{0}}, refused).ok());
}

TEST(ControllerOutOfService, ARobotBeingPickedLeavesOnceItsStopIsServed) {
  Harness h;
  const auto skus = skus_at_distinct_sites(2);
  const SiteId a = site_id(skus[0]);
  h.world.picker_site[0] = a.value;
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  Millis t = t0 + Millis{30'000};
  h.send(t, RobotArrived{RobotId{0}, a});
  h.send(t += Millis{1'000}, PickerArrived{PickerId{0}});
  EXPECT_THAT(h.send(t += Millis{1'000}, RobotOutOfService{RobotId{0}}), IsEmpty());  // not yet
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kBeingPicked);
  std::vector<Command> refused;
  EXPECT_FALSE(h.try_send(t, RobotOutOfService{RobotId{0}}, refused).ok());
  const LineId line = h.ctl.task(PickerId{0})->lines.at(0).line;
  const auto out = h.send(t += Millis{5'000}, LineConfirmed{PickerId{0}, line});
  // No DriveTo for it: it is out, its order (a unit picked) kept on board
  // with its other line waiting for it.
  EXPECT_THAT(all_of<DriveTo>(out), IsEmpty());
  EXPECT_THAT(only<RobotTakenOut>(out).requeued, IsEmpty());
  EXPECT_EQ(h.ctl.robot(RobotId{0})->state, RobotState::kOutOfService);
  EXPECT_EQ(h.ctl.picker(PickerId{0})->state, PickerState::kIdle);
  const auto order = *h.ctl.order(OrderId{0});
  EXPECT_EQ(order.robot, RobotId{0});
  EXPECT_EQ(order.lines[0].state, LineState::kPicked);
  EXPECT_EQ(order.lines[1].state, LineState::kAssigned);
}

TEST(ControllerOutOfService, FinishedOrdersStayOnItAndArePackedWhenItIsBack) {
  Harness h;
  const auto skus = skus_at_distinct_sites(1);
  const SiteId a = site_id(skus[0]);
  h.world.picker_site[0] = a.value;
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  Millis t = t0 + Millis{30'000};
  h.send(t, RobotArrived{RobotId{0}, a});
  h.send(t += Millis{1'000}, PickerArrived{PickerId{0}});
  const LineId line = h.ctl.task(PickerId{0})->lines.at(0).line;
  const auto to_packing =
      only<DriveTo>(h.send(t += Millis{5'000}, LineConfirmed{PickerId{0}, line}));
  EXPECT_EQ(to_packing.destination, Destination::kPacking);
  // Out on the way to packing: nothing to re-queue, the goods are on board.
  const auto out = h.send(t += Millis{5'000}, RobotOutOfService{RobotId{0}});
  EXPECT_THAT(only<RobotTakenOut>(out).requeued, IsEmpty());
  EXPECT_EQ(h.ctl.order(OrderId{0})->state, OrderState::kPicked);
  EXPECT_THAT(ids(h.ctl.robot(RobotId{0})->orders), ElementsAre(0u));
  const auto back = only<DriveTo>(h.send(t += Millis{60'000}, RobotBackInService{RobotId{0}, {}}));
  EXPECT_EQ(back.destination, Destination::kPacking);
  h.send(t += Millis{30'000}, RobotArrived{RobotId{0}, back.site});
  h.send(t += Millis{15'000}, RobotUnloaded{RobotId{0}});
  EXPECT_EQ(h.ctl.order(OrderId{0})->state, OrderState::kPacked);
}

TEST(ControllerOutOfService, AParkedRobotOutOfServiceIsGivenNoWorkUntilBack) {
  Harness h;
  const auto skus = skus_at_distinct_sites(1);
  h.send(t0, RobotIdle{RobotId{0}});
  EXPECT_THAT(only<RobotTakenOut>(h.send(t0, RobotOutOfService{RobotId{0}})).requeued, IsEmpty());
  EXPECT_THAT(h.send(t0 + Millis{1'000}, OrderReceived{make_order(0, skus)}), IsEmpty());
  std::vector<Command> refused;
  EXPECT_FALSE(h.try_send(t0 + Millis{1'000}, RobotAtInduction{RobotId{0}}, refused).ok());
  EXPECT_FALSE(h.try_send(t0 + Millis{1'000}, RobotBackInService{RobotId{1}, {}}, refused).ok());
  const auto back = only<DriveTo>(h.send(t0 + Millis{2'000}, RobotBackInService{RobotId{0}, {}}));
  EXPECT_EQ(back.destination, Destination::kInduction);
  EXPECT_FALSE(h.try_send(t0 + Millis{2'000}, RobotBackInService{RobotId{0}, {}}, refused).ok());
  EXPECT_EQ(only<QueueForInduction>(h.send(t0 + Millis{3'000}, RobotArrived{RobotId{0}, back.site}))
                .robot,
            RobotId{0});
}

// ---------------------------------------------------------------- forget ----

TEST(ControllerForget, APackedOrderIsForgottenAndItsIdStaysUsed) {
  Harness h(one_tote_config());
  const auto skus = skus_at_distinct_sites(1);
  const SiteId a = site_id(skus[0]);
  h.world.picker_site[0] = a.value;
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.send(t0, OrderReceived{make_order(1, skus)});
  h.induct(t0, 0);
  Millis t = t0 + Millis{30'000};
  h.send(t, RobotArrived{RobotId{0}, a});
  h.send(t += Millis{5'000}, PickerArrived{PickerId{0}});
  const LineId line = h.ctl.task(PickerId{0})->lines.at(0).line;
  std::vector<Command> out;
  const Status open = h.ctl.forget(OrderId{0});
  ASSERT_FALSE(open.ok());
  EXPECT_THAT(open.error().message, HasSubstr("is picking: expected packed or cancelled"));
  const auto to_packing =
      only<DriveTo>(h.send(t += Millis{5'000}, LineConfirmed{PickerId{0}, line}));
  h.send(t += Millis{30'000}, RobotArrived{RobotId{0}, to_packing.site});
  h.send(t += Millis{15'000}, RobotUnloaded{RobotId{0}});
  ASSERT_EQ(h.ctl.order(OrderId{0})->state, OrderState::kPacked);

  ASSERT_TRUE(h.ctl.forget(OrderId{0}).ok());
  EXPECT_EQ(h.ctl.order(OrderId{0}), std::nullopt);
  EXPECT_EQ(h.ctl.line(line), std::nullopt);
  const Status again = h.ctl.forget(OrderId{0});
  ASSERT_FALSE(again.ok());
  EXPECT_THAT(again.error().message, HasSubstr("order 0 is finished and forgotten"));
  const Status reused = h.try_send(t, OrderReceived{make_order(0, skus)}, out);
  ASSERT_FALSE(reused.ok());
  EXPECT_THAT(reused.error().message, HasSubstr("already used by an order that is finished"));
  const Status cancel = h.try_send(t, OrderCancelled{OrderId{0}}, out);
  ASSERT_FALSE(cancel.ok());
  EXPECT_THAT(cancel.error().message, HasSubstr("finished and forgotten"));
  EXPECT_THAT(out, IsEmpty());
  // The queued order is untouched, and the robot takes it.
  EXPECT_EQ(h.ctl.order(OrderId{1})->state, OrderState::kQueued);
  EXPECT_FALSE(h.ctl.forget(OrderId{1}).ok());
  h.send(t += Millis{30'000}, RobotArrived{RobotId{0}, h.ctl.robot(RobotId{0})->site});
  EXPECT_THAT(loaded(h, h.send(t += Millis{30'000}, RobotAtInduction{RobotId{0}})),
              ElementsAre(1u));
}

TEST(ControllerForget, TheRecordsOfForgottenOrdersAreFreedChunkByChunk) {
  Harness h;
  const auto skus = skus_at_distinct_sites(1);
  constexpr uint32_t kOrders = 1100;  // ids 0..1099: chunks of 512 orders, of 1024 lines
  for (uint32_t o = 0; o < kOrders; ++o) h.send(t0, OrderReceived{make_order(o, skus)});
  EXPECT_EQ(h.ctl.order_records_held(), 3u * 512);
  EXPECT_EQ(h.ctl.line_records_held(), 2u * 1024);
  for (uint32_t o = 0; o < kOrders; ++o) h.send(t0, OrderCancelled{OrderId{o}});
  // Out of order, as orders finish: odd ids, then even ones.
  for (uint32_t o = 1; o < kOrders; o += 2) ASSERT_TRUE(h.ctl.forget(OrderId{o}).ok()) << o;
  EXPECT_EQ(h.ctl.order_records_held(), 3u * 512);
  for (uint32_t o = 0; o < kOrders; o += 2) ASSERT_TRUE(h.ctl.forget(OrderId{o}).ok()) << o;
  // What stays is the chunk whose ids 1100..1535 are still to come.
  EXPECT_EQ(h.ctl.order_records_held(), 512u);
  EXPECT_EQ(h.ctl.line_records_held(), 1024u);
  EXPECT_EQ(h.ctl.queued_orders(), 0u);
  // A freed id is refused as used; the next one is taken.
  std::vector<Command> out;
  EXPECT_FALSE(h.try_send(t0, OrderReceived{make_order(5, skus)}, out).ok());
  h.send(t0, OrderReceived{make_order(kOrders, skus)});
  EXPECT_EQ(h.ctl.order(OrderId{kOrders})->state, OrderState::kQueued);
  EXPECT_EQ(h.ctl.order(OrderId{kOrders})->lines.size(), 1u);
}

TEST(ControllerForget, ACancelledOrderIsKeptWhileUnitsOfItAreAboard) {
  Harness h;
  const auto skus = skus_at_distinct_sites(2);
  const SiteId a = site_id(skus[0]), b = site_id(skus[1]);
  h.world.picker_site[0] = a.value;
  h.send(t0, h.login(0, 0));
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, OrderReceived{make_order(0, skus)});
  h.induct(t0, 0);
  Millis t = t0 + Millis{30'000};
  h.send(t, RobotArrived{RobotId{0}, a});
  h.send(t += Millis{5'000}, PickerArrived{PickerId{0}});
  const LineId first = h.ctl.task(PickerId{0})->lines.at(0).line;
  h.send(t += Millis{5'000}, LineConfirmed{PickerId{0}, first});
  h.send(t += Millis{3'000}, RobotOutOfService{RobotId{0}});
  h.send(t += Millis{1'000}, OrderCancelled{OrderId{0}});
  const Status aboard = h.ctl.forget(OrderId{0});
  ASSERT_FALSE(aboard.ok());
  EXPECT_THAT(aboard.error().message, HasSubstr("units of it in robot 0's totes"));
  const auto back = only<DriveTo>(h.send(t += Millis{60'000}, RobotBackInService{RobotId{0}, b}));
  h.send(t += Millis{30'000}, RobotArrived{RobotId{0}, back.site});
  h.send(t += Millis{15'000}, RobotUnloaded{RobotId{0}});
  ASSERT_TRUE(h.ctl.forget(OrderId{0}).ok());
  EXPECT_EQ(h.ctl.order(OrderId{0}), std::nullopt);
}

TEST(ControllerForget, ForgottenOrdersInTheBacklogArePassedOver) {
  Harness h;  // K = 2: the backlog keeps 2 robots x 2 orders queued
  const auto skus = skus_at_distinct_sites(1);
  h.send(t0, RobotIdle{RobotId{0}});
  h.send(t0, RobotIdle{RobotId{1}});
  for (uint32_t o = 1000; o < 1004; ++o) h.send(t0, OrderReceived{make_order(o, {skus[0]})});
  BacklogReceived backlog;  // the queue is full: all of it waits
  for (uint32_t o = 0; o < 520; ++o) backlog.orders.push_back(make_order(o, {skus[0]}));
  h.send(t0, backlog);
  EXPECT_EQ(h.ctl.backlog_orders(), 520u);
  // The backlog's first chunk of ids (0..511) is cancelled and forgotten,
  // so freed, before the queue reaches it.
  for (uint32_t o = 0; o < 512; ++o) {
    h.send(t0, OrderCancelled{OrderId{o}});
    ASSERT_TRUE(h.ctl.forget(OrderId{o}).ok()) << o;
  }
  EXPECT_EQ(h.ctl.order_records_held(), 512u);  // 512..1023: 512..519 and 1000..1003
  EXPECT_EQ(h.ctl.backlog_orders(), 8u);
  // Robot 0 takes 1000 and 1001; the queue is refilled from the backlog
  // past the forgotten orders.
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{1}, RobotAtInduction{RobotId{0}})),
              ElementsAre(1000u, 1001u));
  EXPECT_EQ(h.ctl.queued_orders(), 4u);  // 1002, 1003, 512, 513
  EXPECT_EQ(h.ctl.backlog_orders(), 6u);
  EXPECT_THAT(loaded(h, h.send(t0 + Millis{2}, RobotAtInduction{RobotId{1}})),
              ElementsAre(1002u, 1003u));
}

TEST(ControllerForget, AnIdNeverReceivedIsPassedOverSoItsNeighboursCanBeFreed) {
  Harness h;
  const auto skus = skus_at_distinct_sites(1);
  // Ids 0..511 share a chunk; 7 is an order cancelled before its release.
  for (uint32_t o = 0; o < 512; ++o)
    if (o != 7) h.send(t0, OrderReceived{make_order(o, skus)});
  for (uint32_t o = 0; o < 512; ++o)
    if (o != 7) {
      h.send(t0, OrderCancelled{OrderId{o}});
      ASSERT_TRUE(h.ctl.forget(OrderId{o}).ok()) << o;
    }
  EXPECT_EQ(h.ctl.order_records_held(), 512u);  // waits for id 7
  const Status received = h.ctl.pass_over(OrderId{6});
  ASSERT_FALSE(received.ok());
  EXPECT_THAT(received.error().message, HasSubstr("already used for good"));
  ASSERT_TRUE(h.ctl.pass_over(OrderId{7}).ok());
  EXPECT_EQ(h.ctl.order_records_held(), 0u);
  EXPECT_FALSE(h.ctl.pass_over(OrderId{7}).ok());
  std::vector<Command> out;
  EXPECT_FALSE(h.try_send(t0, OrderReceived{make_order(7, skus)}, out).ok());
  // An id received and still open is refused.
  h.send(t0, OrderReceived{make_order(600, skus)});
  const Status open = h.ctl.pass_over(OrderId{600});
  ASSERT_FALSE(open.ok());
  EXPECT_THAT(open.error().message, HasSubstr("was received"));
  EXPECT_EQ(h.ctl.order(OrderId{600})->state, OrderState::kQueued);
}

}  // namespace
}  // namespace fleetpick::controller
