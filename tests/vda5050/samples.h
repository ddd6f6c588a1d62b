// Sample VDA 5050 messages shared by the vda5050 tests.
#pragma once

#include <string>

#include "fleetpick/vda5050/messages.h"
#include "fleetpick/vda5050/order_builder.h"

namespace fleetpick::vda5050::testing {

// Built member by member: brace-initialising nested aggregates of strings
// trips GCC 12's -Wmaybe-uninitialized at -O3.
inline Stop make_stop(const std::string& node, double x, double y, double theta, bool pick,
                      const std::string& action_id, const std::string& description) {
  Stop s;
  s.at.node_id = node;
  s.at.x = x;
  s.at.y = y;
  s.at.theta = theta;
  s.pick = pick;
  s.action_id = action_id;
  s.description = description;
  return s;
}

inline Header sample_header(uint32_t id) {
  return Header{id, "2026-12-15T05:40:36.123Z", "2.1.0", "acme", "amr-1"};
}

// F1 -> F12 (pick L1) -> F40 -> F41 (pick L2).
inline Order sample_order() {
  OrderSpec s;
  s.order_id = "S17";
  s.map_id = "site-a";
  s.start.node_id = "F1";
  s.stops = {make_stop("F12", 3, 0, 0, true, "pick-L1", "line L1"),
             make_stop("F40", 3, 4, 1.57, false, "", ""),
             make_stop("F41", 6, 4, 0, true, "pick-L2", "")};
  Order o = build_order(s).value();
  o.header = sample_header(1);
  return o;
}

// On F1 of sample_order(), standing, with its base and horizon ahead.
inline State sample_state() {
  State s;
  s.header = sample_header(1);
  s.order_id = "S17";
  s.order_update_id = 0;
  s.last_node_id = "F1";
  s.last_node_sequence_id = 0;
  s.driving = false;
  s.paused = false;
  s.distance_since_last_node = 0;
  s.node_states = {{"F1", 0, true, NodePosition{0, 0, 0, {}, {}, "site-a"}},
                   {"F12", 2, true, {}},
                   {"F40", 4, false, {}},
                   {"F41", 6, false, {}}};
  s.edge_states = {{"e-F1-F12", 1, true}, {"e-F12-F40", 3, false}, {"e-F40-F41", 5, false}};
  s.agv_position = AgvPosition{0, 0, 0, "site-a", true, 0.9};
  s.velocity = Velocity{0, 0, 0};
  s.action_states = {{"pick-L1", "waitForTrigger", ActionStatus::kWaiting, {}},
                     {"pick-L2", "waitForTrigger", ActionStatus::kWaiting, {}}};
  s.battery_state = {87.5, false, 48.1, 5000};
  s.safety_state = {EStop::kNone, false};
  return s;
}

inline Factsheet sample_factsheet() {
  Factsheet f;
  f.header = sample_header(0);
  f.series_description = "fleetpick simulated AMR";
  f.default_state_interval = 1.0;
  f.agv_actions = {{"waitForTrigger", {"NODE"}, "waits for the picker's confirm"},
                   {"cancelOrder", {"INSTANT"}, {}},
                   {"startPause", {"INSTANT"}, {}},
                   {"stopPause", {"INSTANT"}, {}},
                   {"stateRequest", {"INSTANT"}, {}},
                   {"factsheetRequest", {"INSTANT"}, {}},
                   {"fleetpick.trigger", {"INSTANT"}, "confirms a waitForTrigger"}};
  return f;
}

}  // namespace fleetpick::vda5050::testing
