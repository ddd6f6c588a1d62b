// The simulated vehicle (vehicle_sim.h) without MQTT: driving, base and
// horizon, waitForTrigger, order updates, cancelOrder, pause, rejections.
#include "fleetpick/vda5050/vehicle_sim.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "fleetpick/vda5050/codec.h"
#include "fleetpick/vda5050/order_builder.h"
#include "fleetpick/vda5050/state_tracker.h"
#include "vda5050/samples.h"

namespace fleetpick::vda5050 {
namespace {

using testing::make_stop;

VehicleConfig config() {
  VehicleConfig c;
  c.manufacturer = "acme";
  c.serial_number = "amr-1";
  c.map_id = "site-a";
  c.speed = 1.0;
  c.start.node_id = "F1";
  return c;
}

// F1 (0,0) -> F12 (3,0) pick L1 -> F40 (3,4) -> F41 (6,4) pick L2.
Order order() { return testing::sample_order(); }

ActionStatus status_of(const State& s, const std::string& id) {
  for (const auto& a : s.action_states) {
    if (a.action_id == id) return a.action_status;
  }
  ADD_FAILURE() << "no action " << id;
  return ActionStatus::kFailed;
}

void run(VehicleSim& v, Millis from, Millis to, Millis step = Millis{100}) {
  for (Millis t = from; t <= to; t += step) v.advance(t);
}

TEST(VehicleSim, DrivesTheBaseAndWaitsForTheTrigger) {
  VehicleSim v(config());
  v.advance(Millis{0});
  ASSERT_TRUE(v.on_order(order(), Millis{0}));
  State s = v.state();
  EXPECT_EQ(s.last_node_id, "F1");
  EXPECT_EQ(s.node_states.size(), 3u);
  run(v, Millis{100}, Millis{1000});
  EXPECT_TRUE(v.state().driving);
  EXPECT_NEAR(v.x(), 1.0, 1e-9);
  run(v, Millis{1100}, Millis{10'000});
  s = v.state();
  EXPECT_EQ(s.last_node_id, "F12");
  EXPECT_EQ(s.last_node_sequence_id, 2u);
  EXPECT_FALSE(s.driving);
  EXPECT_EQ(status_of(s, "pick-L1"), ActionStatus::kRunning);
  EXPECT_EQ(v.waiting_triggers(), std::vector<std::string>{"pick-L1"});
  // The horizon is not driven even after the trigger: F12 is the decision point.
  EXPECT_TRUE(v.trigger("pick-L1", Millis{10'000}));
  EXPECT_FALSE(v.trigger("pick-L1", Millis{10'000}));
  run(v, Millis{10'100}, Millis{20'000});
  s = v.state();
  EXPECT_EQ(status_of(s, "pick-L1"), ActionStatus::kFinished);
  EXPECT_EQ(s.last_node_id, "F12");
  EXPECT_FALSE(s.driving);

  // The master releases the next leg: an update stitched at F12.
  std::vector<Stop> rest = {make_stop("F40", 3, 4, 1.57, false, "", ""),
                            make_stop("F41", 6, 4, 0, true, "pick-L2", "")};
  Order u = build_update(order(), rest).value();
  ASSERT_TRUE(v.on_order(u, Millis{20'000}));
  run(v, Millis{20'100}, Millis{40'000});
  s = v.state();
  EXPECT_EQ(s.last_node_id, "F41");
  EXPECT_EQ(s.order_update_id, 1u);
  EXPECT_EQ(status_of(s, "pick-L2"), ActionStatus::kRunning);
  EXPECT_LT(s.battery_state.battery_charge, 100.0);
}

TEST(VehicleSim, TriggerByInstantActionAndTheTrackerSeesIt) {
  VehicleSim v(config());
  StateTracker t;
  t.expect_order("S17", 0);
  v.advance(Millis{0});
  ASSERT_TRUE(v.on_order(order(), Millis{0}));
  run(v, Millis{100}, Millis{5000});
  (void)t.fold_payload(to_json([&] {
                         State s = v.state();
                         s.header = testing::sample_header(1);
                         return s;
                       }())
                           .dump());
  InstantActions ia;
  ia.actions = {trigger_action("t1", "pick-L1"), trigger_action("t2", "pick-L2")};
  v.on_instant_actions(ia, Millis{5000});
  State s = v.state();
  EXPECT_EQ(status_of(s, "pick-L1"), ActionStatus::kFinished);
  EXPECT_EQ(status_of(s, "t1"), ActionStatus::kFinished);
  EXPECT_EQ(status_of(s, "t2"), ActionStatus::kFailed);  // not there yet
  s.header = testing::sample_header(2);
  auto ev = t.fold_payload(to_json(s).dump());
  ASSERT_TRUE(ev.ok()) << ev.error().message;
  bool finished = false;
  for (const auto& e : *ev) {
    if (const auto* c = std::get_if<ActionChanged>(&e))
      finished |= c->action_id == "pick-L1" && c->to == ActionStatus::kFinished;
  }
  EXPECT_TRUE(finished);
}

TEST(VehicleSim, CancelWhileWaitingThenANewOrder) {
  VehicleSim v(config());
  v.advance(Millis{0});
  ASSERT_TRUE(v.on_order(order(), Millis{0}));
  run(v, Millis{100}, Millis{5000});
  ASSERT_EQ(v.state().last_node_id, "F12");
  // A new order is refused while this one runs.
  OrderSpec next;
  next.order_id = "S17.1";
  next.map_id = "site-a";
  next.start = {"F12", 3, 0, 0};
  next.stops = {make_stop("F41", 6, 0, 0, true, "pick-L2", ""),
                make_stop("F12", 3, 0, 0, true, "pick-L1b", "")};
  const Order o2 = build_order(next).value();
  EXPECT_FALSE(v.on_order(o2, Millis{5000}));
  EXPECT_EQ(v.state().errors.back().error_type, "orderError");

  InstantActions cancel;
  cancel.actions = {cancel_order("c1")};
  v.on_instant_actions(cancel, Millis{5000});
  State s = v.state();
  EXPECT_EQ(status_of(s, "c1"), ActionStatus::kFinished);
  EXPECT_EQ(status_of(s, "pick-L1"), ActionStatus::kFailed);
  EXPECT_TRUE(s.node_states.empty());
  EXPECT_TRUE(s.edge_states.empty());
  EXPECT_EQ(s.order_id, "S17");  // kept

  ASSERT_TRUE(v.on_order(o2, Millis{5000}));
  s = v.state();
  EXPECT_EQ(s.order_id, "S17.1");
  EXPECT_TRUE(s.errors.empty());
  run(v, Millis{5100}, Millis{9000});
  EXPECT_EQ(v.state().last_node_id, "F41");
}

TEST(VehicleSim, CancelWhileWaitingOnTheLastNode) {
  VehicleSim v(config());
  v.advance(Millis{0});
  OrderSpec s;
  s.order_id = "S9";
  s.map_id = "site-a";
  s.start.node_id = "F1";
  s.stops = {make_stop("F12", 3, 0, 0, true, "pick-L9", "")};
  ASSERT_TRUE(v.on_order(build_order(s).value(), Millis{0}));
  run(v, Millis{100}, Millis{5000});
  ASSERT_EQ(status_of(v.state(), "pick-L9"), ActionStatus::kRunning);
  ASSERT_TRUE(v.state().node_states.empty());  // F12 was the last node
  InstantActions cancel;
  cancel.actions = {cancel_order("c9")};
  v.on_instant_actions(cancel, Millis{5000});
  EXPECT_EQ(status_of(v.state(), "c9"), ActionStatus::kFinished);
  EXPECT_EQ(status_of(v.state(), "pick-L9"), ActionStatus::kFailed);
  // Nothing left to cancel now.
  cancel.actions = {cancel_order("c10")};
  v.on_instant_actions(cancel, Millis{5000});
  EXPECT_EQ(status_of(v.state(), "c10"), ActionStatus::kFailed);
}

TEST(VehicleSim, CancelWhileDrivingStopsAtTheNextNode) {
  VehicleSim v(config());
  v.advance(Millis{0});
  ASSERT_TRUE(v.on_order(order(), Millis{0}));
  run(v, Millis{100}, Millis{1500});
  ASSERT_TRUE(v.state().driving);
  InstantActions cancel;
  cancel.actions = {cancel_order("c1")};
  v.on_instant_actions(cancel, Millis{1500});
  EXPECT_EQ(status_of(v.state(), "c1"), ActionStatus::kRunning);
  // Sent again (QoS 0): the same action, listed once, still running.
  v.on_instant_actions(cancel, Millis{1500});
  const auto listed = [&] {
    const auto& a = v.state().action_states;
    return std::count_if(a.begin(), a.end(), [](const auto& x) { return x.action_id == "c1"; });
  };
  EXPECT_EQ(listed(), 1);
  run(v, Millis{1600}, Millis{5000});
  const State s = v.state();
  EXPECT_EQ(s.last_node_id, "F12");
  EXPECT_EQ(status_of(s, "c1"), ActionStatus::kFinished);
  EXPECT_EQ(listed(), 1);
  EXPECT_TRUE(s.node_states.empty());
  EXPECT_FALSE(s.driving);
}

TEST(VehicleSim, RejectsFarOrdersStaleUpdatesAndBadStitches) {
  VehicleSim v(config());
  v.advance(Millis{0});
  OrderSpec far;
  far.order_id = "X";
  far.map_id = "site-a";
  far.start = {"F9", 10, 10, 0};
  far.stops = {make_stop("F10", 11, 10, 0, false, "", "")};
  EXPECT_FALSE(v.on_order(build_order(far).value(), Millis{0}));
  EXPECT_EQ(v.state().errors.back().error_type, "noRouteError");

  ASSERT_TRUE(v.on_order(order(), Millis{0}));
  Order dup = order();
  EXPECT_TRUE(v.on_order(dup, Millis{0}));  // same update id: ignored
  Order bad = build_update(order(), {make_stop("F40", 3, 4, 0, false, "", "")}).value();
  bad.nodes[0].node_id = "F1";  // not the decision point
  EXPECT_FALSE(v.on_order(bad, Millis{0}));
  EXPECT_EQ(v.state().errors.back().error_type, "orderUpdateError");
}

TEST(VehicleSim, PauseHoldsTheVehicle) {
  VehicleSim v(config());
  v.advance(Millis{0});
  ASSERT_TRUE(v.on_order(order(), Millis{0}));
  InstantActions pause;
  pause.actions = {simple_instant("startPause", "p1")};
  v.on_instant_actions(pause, Millis{0});
  run(v, Millis{100}, Millis{2000});
  EXPECT_EQ(v.x(), 0.0);
  EXPECT_TRUE(*v.state().paused);
  pause.actions = {simple_instant("stopPause", "p2")};
  v.on_instant_actions(pause, Millis{2000});
  run(v, Millis{2100}, Millis{3000});
  EXPECT_GT(v.x(), 0.5);
  EXPECT_TRUE(v.take_changed());
  EXPECT_FALSE(v.take_changed());
}

// The master gives each edge the grid route's length (longer than the
// straight line, around corners): the vehicle takes length/speed for it,
// moving along the straight line by the fraction of the length covered.
TEST(VehicleSim, AnEdgeLongerThanTheStraightLineTakesLengthOverSpeed) {
  VehicleConfig c = config();
  c.speed = 2.0;
  VehicleSim v(c);
  v.advance(Millis{0});
  Order o = order();  // F1 (0,0) -> F12 (3,0): 3 m straight
  ASSERT_TRUE(o.edges[0].length.has_value());
  EXPECT_DOUBLE_EQ(*o.edges[0].length, 3.0);
  o.edges[0].length = 6.0;  // the route: twice the straight line
  ASSERT_TRUE(v.on_order(o, Millis{0}));
  // At 2 m/s, 6 m take 3 s: after 1.5 s half the length is covered, so the
  // vehicle is half way along the straight line.
  run(v, Millis{100}, Millis{1500});
  EXPECT_NEAR(v.x(), 1.5, 1e-9);
  EXPECT_NEAR(v.y(), 0.0, 1e-9);
  EXPECT_NEAR(v.state().distance_since_last_node.value_or(-1), 3.0, 1e-9);
  EXPECT_TRUE(v.state().driving);
  run(v, Millis{1600}, Millis{2900});
  EXPECT_EQ(v.state().last_node_id, "F1");  // 1.5 s at straight-line time, not there yet
  EXPECT_NEAR(v.x(), 2.9, 1e-9);
  v.advance(Millis{3000});
  EXPECT_EQ(v.state().last_node_id, "F12");
  EXPECT_NEAR(v.x(), 3.0, 1e-9);
  EXPECT_EQ(status_of(v.state(), "pick-L1"), ActionStatus::kRunning);

  // A length shorter than the straight line is not believed: the straight
  // line is driven (F1 to F12, 3 m at 2 m/s: 1.5 s).
  VehicleSim w(c);
  w.advance(Millis{0});
  Order p = order();
  p.edges[0].length = 1.0;
  ASSERT_TRUE(w.on_order(p, Millis{0}));
  run(w, Millis{100}, Millis{1400});
  EXPECT_EQ(w.state().last_node_id, "F1");
  EXPECT_NEAR(w.x(), 2.8, 1e-9);
  w.advance(Millis{1500});
  EXPECT_EQ(w.state().last_node_id, "F12");
}

}  // namespace
}  // namespace fleetpick::vda5050
