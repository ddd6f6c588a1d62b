// Builds VDA 5050 orders from a robot's ordered stops (pure functions).
//
// Ids are stable, so an order update names the same nodes and edges:
//   node id     = the fiducial id string of the stop (e.g. "F12")
//   edge id     = "e-" + from node + "-" + to node (e.g. "e-F12-F40")
//   sequenceId  = 0, 2, 4, ... for nodes and 1, 3, 5, ... for edges (6.6.2),
//                 continuing from the stitching node in an update
//
// Base and horizon: the base (released) runs from the current node up to and
// including the next pick node; everything after it is horizon (not
// released). Why: the spec says the base cannot be changed once sent
// (6.6.2), only the horizon can. Releasing one pick at a time keeps every
// stop after the next pick open to reordering, so a skip decided while the
// robot drives to its next pick is a plain order update. The robot never
// loses time to this: it stands at the pick node anyway until the picker
// confirms (waitForTrigger), and the master releases the next leg as soon as
// it sees that action FINISHED (build_update with the remaining stops).
//
// A skip while the robot waits at a pick (the dwell timer ran out: the
// master's waitForTrigger timeout of 6.8) cannot be an update, since the
// waiting node is base: it is cancel_order() and then a new order from the
// robot's node (docs/vda5050.md has the sequence).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/vda5050/messages.h"

namespace fleetpick::vda5050 {

inline constexpr std::string_view kWaitForTrigger = "waitForTrigger";
// Our instant action that confirms a waitForTrigger (the picker pressed
// confirm): actionParameters {"key": "actionId", "value": <the
// waitForTrigger's actionId>}. See docs/vda5050.md, "The trigger".
inline constexpr std::string_view kTriggerAction = "fleetpick.trigger";

struct Waypoint {
  std::string node_id;  // the fiducial id, e.g. "F12"
  double x = 0, y = 0, theta = 0;
};

struct Stop {
  Waypoint at;
  bool pick = false;        // a pick stop gets a waitForTrigger action
  std::string action_id;    // its actionId (REQUIRED when pick), unique per order
  std::string description;  // e.g. "line L17"; empty: none
  // The edge's length from the node before (the route's, e.g. the grid
  // route between the fiducials); nullopt: the straight line.
  std::optional<double> length;
};

struct OrderSpec {
  std::string order_id;
  uint32_t order_update_id = 0;
  std::string map_id;
  Waypoint start;  // where the robot is now: the order's first node
  std::vector<Stop> stops;
  double allowed_deviation_xy = 0.1;  // metres; how close counts as "on the node"
};

// The node id of a fiducial: "F" + its id (F12). The master and agv-sim
// (--scenario) name the site's nodes this way.
std::string fiducial_node_id(uint32_t fiducial);
std::string edge_id(std::string_view from_node, std::string_view to_node);
Action wait_for_trigger(const std::string& action_id);
Action trigger_action(const std::string& trigger_action_id, const std::string& wait_action_id);

// A new order (orderUpdateId from the spec). The header is left for the
// sender to stamp. Errors: a pick without an action id, a duplicate action
// id, a stop that repeats the node before it (a zero-length edge).
Result<Order> build_order(const OrderSpec& spec);

// The update of `current` that replaces everything after its decision point
// (last released node) with `remaining`: same orderId, orderUpdateId + 1,
// the decision point sent again unchanged as the stitching node (6.6.2),
// sequenceIds continuing from it, base released up to the next pick. Used
// both to release the next leg after a pick and to reorder the horizon
// after a skip. Error if `current` has no released node.
Result<Order> build_update(const Order& current, const std::vector<Stop>& remaining,
                           double allowed_deviation_xy = 0.1);

// The decision point: the last released node of an order, if any.
std::optional<Node> decision_point(const Order& order);

// The instant action that cancels the robot's order (6.8.1 cancelOrder).
Action cancel_order(const std::string& action_id);
Action simple_instant(std::string_view action_type, const std::string& action_id);

}  // namespace fleetpick::vda5050
