// The pure half of src/fleetpick/vda5050: codec round trips and errors,
// topics and headers, the order builder and the state tracker.
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <variant>

#include "fleetpick/vda5050/codec.h"
#include "fleetpick/vda5050/order_builder.h"
#include "fleetpick/vda5050/state_tracker.h"
#include "fleetpick/vda5050/topics.h"
#include "vda5050/samples.h"

namespace fleetpick::vda5050 {
namespace {

using testing::make_stop;
using testing::sample_order;
using testing::sample_state;

// ---- codec ------------------------------------------------------------------

TEST(Codec, OrderRoundTrips) {
  const Order o = sample_order();
  auto back = parse_order(to_json(o).dump());
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->order_id, o.order_id);
  ASSERT_EQ(back->nodes.size(), o.nodes.size());
  ASSERT_EQ(back->edges.size(), o.edges.size());
  EXPECT_EQ(back->nodes[1].actions.at(0).action_type, "waitForTrigger");
  EXPECT_EQ(back->nodes[1].node_position->map_id, "site-a");
  EXPECT_EQ(back->edges[0].edge_id, "e-F1-F12");
  EXPECT_EQ(to_json(*back), to_json(o));
}

TEST(Codec, StateRoundTrips) {
  const State s = sample_state();
  auto back = parse_state(to_json(s).dump());
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(to_json(*back), to_json(s));
}

TEST(Codec, OtherKindsRoundTrip) {
  InstantActions ia;
  ia.header = testing::sample_header(3);
  ia.actions.push_back(cancel_order("c1"));
  ia.actions.push_back(trigger_action("t1", "pick-L1"));
  auto ia2 = parse_instant_actions(to_json(ia).dump());
  ASSERT_TRUE(ia2.ok()) << ia2.error().message;
  EXPECT_EQ(to_json(*ia2), to_json(ia));

  Connection c{testing::sample_header(0), ConnectionState::kConnectionBroken};
  auto c2 = parse_connection(to_json(c).dump());
  ASSERT_TRUE(c2.ok()) << c2.error().message;
  EXPECT_EQ(c2->connection_state, ConnectionState::kConnectionBroken);

  Visualization v{testing::sample_header(9), AgvPosition{1, 2, 0.5, "site-a", true, {}}, {}};
  auto v2 = parse_visualization(to_json(v).dump());
  ASSERT_TRUE(v2.ok()) << v2.error().message;
  EXPECT_EQ(v2->agv_position->y, 2);

  Factsheet f = testing::sample_factsheet();
  auto f2 = parse_factsheet(to_json(f).dump());
  ASSERT_TRUE(f2.ok()) << f2.error().message;
  EXPECT_EQ(f2->agv_actions.size(), f.agv_actions.size());
  EXPECT_EQ(f2->speed_max, f.speed_max);
}

TEST(Codec, ErrorsNameTheFieldAndWhatWasExpected) {
  nlohmann::json j = to_json(sample_state());
  j["actionStates"][0]["actionStatus"] = "DONE";
  auto r = parse_state(j.dump());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("state: actionStates[0].actionStatus: expected one of"),
            std::string::npos)
      << r.error().message;
  EXPECT_NE(r.error().message.find("got \"DONE\""), std::string::npos) << r.error().message;

  j = to_json(sample_state());
  j.erase("batteryState");
  r = parse_state(j.dump());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "state: batteryState: expected an object, missing");

  j = to_json(sample_order());
  j["nodes"][1]["sequenceId"] = -2;
  auto o = parse_order(j.dump());
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.error().message.find("nodes[1].sequenceId"), std::string::npos) << o.error().message;

  j = to_json(sample_order());
  j["edges"].erase(0);
  o = parse_order(j.dump());
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.error().message.find("one fewer than nodes"), std::string::npos);

  j = to_json(sample_state());
  j["version"] = "3.0.0";
  EXPECT_FALSE(parse_state(j.dump()).ok());
}

TEST(Codec, GarbageNeverCrashes) {
  const std::string inputs[] = {"",
                                "{",
                                "null",
                                "[]",
                                "42",
                                "\"state\"",
                                "{}",
                                "{\"headerId\": 1e400}",
                                "{\"headerId\": -1, \"timestamp\": 3}",
                                std::string("{\"a\":\"\xff\xfe\"}"),
                                "{\"nodeStates\": [1,2,3]}",
                                std::string(1000, '[')};
  for (const auto& in : inputs) {
    EXPECT_FALSE(parse_state(in).ok()) << in;
    EXPECT_FALSE(parse_order(in).ok()) << in;
    EXPECT_FALSE(parse_instant_actions(in).ok()) << in;
    EXPECT_FALSE(parse_connection(in).ok()) << in;
    EXPECT_FALSE(parse_factsheet(in).ok()) << in;
  }
  // Every prefix of a valid message is rejected or parsed, never a crash.
  const std::string text = to_json(sample_state()).dump();
  for (size_t n = 0; n < text.size(); n += 7) (void)parse_state(text.substr(0, n));
}

TEST(Codec, InstantActionsArrayIsNamedPerVersion) {
  InstantActions ia;
  ia.header = testing::sample_header(3);
  ia.actions.push_back(cancel_order("c1"));
  EXPECT_TRUE(to_json(ia).contains("actions"));
  ia.header.version = "2.0.0";
  const nlohmann::json old = to_json(ia);
  EXPECT_TRUE(old.contains("instantActions"));
  EXPECT_FALSE(old.contains("actions"));
  auto back = parse_instant_actions(old.dump());
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->actions.size(), 1u);
  EXPECT_EQ(back->actions[0].action_type, "cancelOrder");
}

TEST(Codec, Versions) {
  EXPECT_EQ(*parse_version("2.0.0"), ProtocolVersion::kV2_0_0);
  EXPECT_EQ(*parse_version("2.1.0"), ProtocolVersion::kV2_1_0);
  EXPECT_EQ(*parse_version("2.1.13"), ProtocolVersion::kV2_1_0);
  EXPECT_FALSE(parse_version("3.0.0").ok());
  EXPECT_FALSE(parse_version("2.1").ok());
  EXPECT_FALSE(parse_version("2.x.0").ok());
}

// ---- topics -----------------------------------------------------------------

TEST(Topics, BuildAndParse) {
  TopicAddress a{"uagv", "v2", "acme", "amr-007", Topic::kOrder};
  EXPECT_EQ(topic_string(a), "uagv/v2/acme/amr-007/order");
  auto back = parse_topic("uagv/v2/acme/amr-007/instantActions");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->serial_number, "amr-007");
  EXPECT_EQ(back->topic, Topic::kInstantActions);
  EXPECT_FALSE(parse_topic("uagv/v2/acme/order").ok());
  EXPECT_FALSE(parse_topic("uagv/v2/acme/x/orders").ok());
  EXPECT_FALSE(parse_topic("uagv/v2//x/order").ok());
  EXPECT_EQ(topic_filter(Topic::kState), "uagv/v2/+/+/state");
  EXPECT_TRUE(check_topic_level("serial", "AMR_01.a:b-c"));
  EXPECT_FALSE(check_topic_level("serial", "a/b"));
  EXPECT_FALSE(check_topic_level("serial", "$SYS"));
  EXPECT_FALSE(check_topic_level("serial", ""));
}

TEST(Topics, DeliveryFollowsTheSpec) {
  EXPECT_EQ(delivery_for(Topic::kConnection).qos, 1);
  EXPECT_TRUE(delivery_for(Topic::kConnection).retain);
  EXPECT_TRUE(delivery_for(Topic::kFactsheet).retain);
  for (Topic t : {Topic::kOrder, Topic::kInstantActions, Topic::kState, Topic::kVisualization}) {
    EXPECT_EQ(delivery_for(t).qos, 0);
    EXPECT_FALSE(delivery_for(t).retain);
  }
}

TEST(Topics, HeaderIdPerTopicAndTimestamp) {
  using namespace std::chrono;
  // 2026-12-15T05:40:36.123Z
  const system_clock::time_point t{milliseconds(1797313236123LL)};
  HeaderStamper h("acme", "amr-1", ProtocolVersion::kV2_1_0, [t] { return t; });
  EXPECT_EQ(h.next(Topic::kState).header_id, 0u);
  EXPECT_EQ(h.next(Topic::kState).header_id, 1u);
  EXPECT_EQ(h.next(Topic::kOrder).header_id, 0u);
  const Header s = h.next(Topic::kState);
  EXPECT_EQ(s.header_id, 2u);
  EXPECT_EQ(s.timestamp, "2026-12-15T05:40:36.123Z");
  EXPECT_EQ(s.version, "2.1.0");
  EXPECT_EQ(iso8601_utc(system_clock::time_point{milliseconds(5)}), "1970-01-01T00:00:00.005Z");
  HeaderStamper old("acme", "amr-1", ProtocolVersion::kV2_0_0, [t] { return t; });
  EXPECT_EQ(old.next(Topic::kState).version, "2.0.0");
}

// ---- order builder ----------------------------------------------------------

OrderSpec spec_with_two_picks() {
  OrderSpec s;
  s.order_id = "S17";
  s.map_id = "site-a";
  s.start.node_id = "F1";
  s.stops = {make_stop("F12", 3, 0, 0, true, "pick-L1", "line L1"),
             make_stop("F40", 3, 4, 1.57, false, "", ""),
             make_stop("F41", 6, 4, 0, true, "pick-L2", ""),
             make_stop("F99", 9, 9, 0, false, "", "induction")};
  return s;
}

TEST(OrderBuilder, IdsSequenceAndBaseUpToTheNextPick) {
  auto o = build_order(spec_with_two_picks());
  ASSERT_TRUE(o.ok()) << o.error().message;
  ASSERT_EQ(o->nodes.size(), 5u);
  ASSERT_EQ(o->edges.size(), 4u);
  for (size_t i = 0; i < o->nodes.size(); ++i) EXPECT_EQ(o->nodes[i].sequence_id, 2 * i);
  for (size_t i = 0; i < o->edges.size(); ++i) EXPECT_EQ(o->edges[i].sequence_id, 2 * i + 1);
  EXPECT_EQ(o->edges[0].edge_id, "e-F1-F12");
  EXPECT_EQ(o->edges[1].edge_id, "e-F12-F40");
  EXPECT_DOUBLE_EQ(*o->edges[1].length, 4.0);
  // Base: F1, e-F1-F12, F12 (the first pick). Horizon: the rest.
  EXPECT_TRUE(o->nodes[0].released);
  EXPECT_TRUE(o->edges[0].released);
  EXPECT_TRUE(o->nodes[1].released);
  EXPECT_FALSE(o->edges[1].released);
  EXPECT_FALSE(o->nodes[2].released);
  EXPECT_FALSE(o->nodes[4].released);
  ASSERT_EQ(o->nodes[1].actions.size(), 1u);
  EXPECT_EQ(o->nodes[1].actions[0].action_type, "waitForTrigger");
  EXPECT_EQ(o->nodes[1].actions[0].action_id, "pick-L1");
  EXPECT_EQ(o->nodes[1].actions[0].blocking_type, BlockingType::kHard);
  EXPECT_EQ(*o->nodes[1].node_description, "line L1");
  EXPECT_EQ(o->nodes[2].node_position->map_id, "site-a");
  EXPECT_EQ(decision_point(*o)->node_id, "F12");
}

TEST(OrderBuilder, NoPickReleasesEverything) {
  OrderSpec s = spec_with_two_picks();
  for (auto& stop : s.stops) stop.pick = false;
  auto o = build_order(s);
  ASSERT_TRUE(o.ok());
  for (const auto& n : o->nodes) EXPECT_TRUE(n.released);
  for (const auto& e : o->edges) EXPECT_TRUE(e.released);
}

TEST(OrderBuilder, UpdateReleasesTheNextLegWithStableIds) {
  auto o = build_order(spec_with_two_picks());
  ASSERT_TRUE(o.ok());
  // After pick-L1 is triggered: release to the next pick, same stops.
  const OrderSpec spec = spec_with_two_picks();
  const std::vector<Stop> rest(spec.stops.begin() + 1, spec.stops.end());
  auto u = build_update(*o, rest);
  ASSERT_TRUE(u.ok()) << u.error().message;
  EXPECT_EQ(u->order_id, "S17");
  EXPECT_EQ(u->order_update_id, 1u);
  ASSERT_EQ(u->nodes.size(), 4u);
  // The stitching node is the decision point, unchanged.
  EXPECT_EQ(u->nodes[0].node_id, "F12");
  EXPECT_EQ(u->nodes[0].sequence_id, 2u);
  EXPECT_EQ(to_json(Order{{}, "", 0, {u->nodes[0]}, {}}),
            to_json(Order{{}, "", 0, {o->nodes[1]}, {}}));
  // Same edge ids and sequence ids as in the first order.
  for (size_t i = 0; i < u->edges.size(); ++i) {
    EXPECT_EQ(u->edges[i].edge_id, o->edges[i + 1].edge_id);
    EXPECT_EQ(u->edges[i].sequence_id, o->edges[i + 1].sequence_id);
  }
  EXPECT_TRUE(u->nodes[2].released);   // F41, the next pick
  EXPECT_FALSE(u->nodes[3].released);  // F99
  EXPECT_EQ(decision_point(*u)->node_id, "F41");
}

TEST(OrderBuilder, UpdateReordersTheHorizonAfterASkip) {
  auto o = build_order(spec_with_two_picks());
  ASSERT_TRUE(o.ok());
  // Skip decided while driving to F12: F41 first, then F12 is not in the
  // horizon (it is base) — the horizon after F12 is reordered.
  std::vector<Stop> reordered = {make_stop("F41", 6, 4, 0, true, "pick-L2", ""),
                                 make_stop("F40", 3, 4, 0, false, "", ""),
                                 make_stop("F99", 9, 9, 0, false, "", "")};
  auto u = build_update(*o, reordered);
  ASSERT_TRUE(u.ok()) << u.error().message;
  EXPECT_EQ(u->order_update_id, 1u);
  EXPECT_EQ(u->edges[0].edge_id, "e-F12-F41");
  EXPECT_EQ(u->nodes[1].sequence_id, 4u);
  EXPECT_TRUE(u->nodes[1].released);
  EXPECT_FALSE(u->nodes[2].released);
}

TEST(OrderBuilder, RejectsBadSpecs) {
  OrderSpec s = spec_with_two_picks();
  s.stops[0].action_id = "";
  EXPECT_FALSE(build_order(s).ok());
  s = spec_with_two_picks();
  s.stops[2].action_id = "pick-L1";
  auto r = build_order(s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("pick-L1"), std::string::npos);
  s = spec_with_two_picks();
  s.stops[0].at.node_id = "F1";
  EXPECT_FALSE(build_order(s).ok());
  s = spec_with_two_picks();
  s.order_id = "";
  EXPECT_FALSE(build_order(s).ok());
  Order empty;
  EXPECT_FALSE(build_update(empty, {}).ok());
}

// ---- state tracker ----------------------------------------------------------

template <typename T>
std::vector<T> only(const std::vector<TrackerEvent>& events) {
  std::vector<T> out;
  for (const auto& e : events) {
    if (const T* t = std::get_if<T>(&e)) out.push_back(*t);
  }
  return out;
}

TEST(StateTracker, ReportsProgressActionsAndAcceptance) {
  StateTracker t;
  t.expect_order("S17", 0);
  State s = sample_state();  // on F1, order S17/0, pick-L1 WAITING
  auto ev = t.fold(s);
  ASSERT_EQ(only<OrderAccepted>(ev).size(), 1u);
  EXPECT_EQ(only<NodeReached>(ev).at(0).node_id, "F1");
  EXPECT_EQ(only<ActionChanged>(ev).at(0).to, ActionStatus::kWaiting);
  EXPECT_FALSE(only<ActionChanged>(ev).at(0).from.has_value());

  // Next state: drove on, still no node.
  s.header.header_id++;
  s.driving = true;
  ev = t.fold(s);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_TRUE(only<DrivingChanged>(ev).at(0).driving);

  // Reached F12 and the trigger runs.
  s.header.header_id++;
  s.driving = false;
  s.last_node_id = "F12";
  s.last_node_sequence_id = 2;
  s.node_states.erase(s.node_states.begin());
  s.action_states[0].action_status = ActionStatus::kRunning;
  ev = t.fold(s);
  ASSERT_EQ(only<NodeReached>(ev).size(), 1u);
  EXPECT_EQ(only<NodeReached>(ev)[0].node_id, "F12");
  ASSERT_EQ(only<ActionChanged>(ev).size(), 1u);
  EXPECT_EQ(*only<ActionChanged>(ev)[0].from, ActionStatus::kWaiting);
  EXPECT_EQ(only<ActionChanged>(ev)[0].to, ActionStatus::kRunning);
  EXPECT_TRUE(only<OrderAccepted>(ev).empty());
}

TEST(StateTracker, DuplicateAndOutOfOrderStatesAreIgnored) {
  StateTracker t;
  State s = sample_state();
  s.header.header_id = 10;
  (void)t.fold(s);
  State old = s;
  old.header.header_id = 9;
  old.driving = true;
  EXPECT_TRUE(t.fold(old).empty());
  EXPECT_TRUE(t.fold(s).empty());  // the same headerId again
  EXPECT_EQ(t.stale(), 2u);
  EXPECT_FALSE(t.last()->driving);
  // After resync (the vehicle came back), headerId 0 is taken.
  t.resync();
  State restarted = s;
  restarted.header.header_id = 0;
  restarted.driving = true;
  EXPECT_FALSE(t.fold(restarted).empty());
  EXPECT_TRUE(t.last()->driving);
}

TEST(StateTracker, ALostStateDoesNotLoseANode) {
  StateTracker t;
  State s = sample_state();  // nodeStates: F12 (2), F40 (4), F41 (6)
  (void)t.fold(s);
  s.header.header_id += 2;
  s.last_node_id = "F41";
  s.last_node_sequence_id = 6;
  s.node_states.clear();
  const auto reached = only<NodeReached>(t.fold(s));
  ASSERT_EQ(reached.size(), 3u);
  EXPECT_EQ(reached[0].node_id, "F12");
  EXPECT_EQ(reached[1].node_id, "F40");
  EXPECT_EQ(reached[2].node_id, "F41");
}

TEST(StateTracker, ErrorsPausedBattery) {
  StateTracker t;
  State s = sample_state();
  (void)t.fold(s);
  s.header.header_id++;
  s.errors.push_back({"laserBlocked", {}, "front scanner", ErrorLevel::kWarning});
  s.paused = true;
  s.battery_state.battery_charge -= 0.4;
  auto ev = t.fold(s);
  ASSERT_EQ(only<ErrorRaised>(ev).size(), 1u);
  EXPECT_EQ(only<ErrorRaised>(ev)[0].error.error_level, ErrorLevel::kWarning);
  EXPECT_TRUE(only<PausedChanged>(ev).at(0).paused);
  EXPECT_TRUE(only<BatteryChanged>(ev).empty());  // < 1 point
  EXPECT_FALSE(t.has_fatal_error());
  s.header.header_id++;
  s.errors = {{"driveFault", {}, std::nullopt, ErrorLevel::kFatal}};
  s.battery_state.battery_charge -= 0.7;  // 1.1 below the last reported
  ev = t.fold(s);
  EXPECT_EQ(only<ErrorRaised>(ev).at(0).error.error_type, "driveFault");
  EXPECT_EQ(only<ErrorCleared>(ev).at(0).error_type, "laserBlocked");
  EXPECT_EQ(only<BatteryChanged>(ev).size(), 1u);
  EXPECT_TRUE(t.has_fatal_error());
}

TEST(StateTracker, GarbageIsRejectedAndCounted) {
  StateTracker t;
  EXPECT_FALSE(t.fold_payload("{not json").ok());
  EXPECT_FALSE(t.fold_payload("{}").ok());
  nlohmann::json j = to_json(sample_state());
  j["driving"] = "yes";
  auto r = t.fold_payload(j.dump());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("driving"), std::string::npos);
  EXPECT_EQ(t.rejected(), 3u);
  EXPECT_FALSE(t.last().has_value());
  EXPECT_TRUE(t.fold_payload(to_json(sample_state()).dump()).ok());
  EXPECT_TRUE(t.last().has_value());
}

TEST(StateTracker, OrderChangedWhenTheVehicleDropsTheOrder) {
  StateTracker t;
  State s = sample_state();
  (void)t.fold(s);
  s.header.header_id++;
  s.order_id = "";
  s.node_states.clear();
  const auto changed = only<OrderChanged>(t.fold(s));
  ASSERT_EQ(changed.size(), 1u);
  EXPECT_EQ(changed[0].order_id, "");
}

}  // namespace
}  // namespace fleetpick::vda5050
