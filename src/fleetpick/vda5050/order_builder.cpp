#include "fleetpick/vda5050/order_builder.h"

#include <fmt/format.h>

#include <cmath>
#include <set>

namespace fleetpick::vda5050 {

namespace {

Node make_node(const Waypoint& at, uint32_t sequence_id, const std::string& map_id,
               double deviation) {
  Node n;
  n.node_id = at.node_id;
  n.sequence_id = sequence_id;
  n.node_position = NodePosition{at.x, at.y, at.theta, deviation, std::nullopt, map_id};
  return n;
}

// Appends `stops` after `nodes.back()`, releasing up to and including the
// first pick; `released` says whether the last node so far is released.
Status append_stops(std::vector<Node>& nodes, std::vector<Edge>& edges,
                    const std::vector<Stop>& stops, const std::string& map_id, double deviation,
                    std::set<std::string>& action_ids) {
  bool released = nodes.back().released;
  for (const auto& stop : stops) {
    const Node& prev = nodes.back();
    if (stop.at.node_id.empty()) return Error{"order: a stop has an empty node id"};
    if (stop.at.node_id == prev.node_id)
      return Error{fmt::format("order: stop {} repeats the node before it (a zero-length edge)",
                               stop.at.node_id)};
    const double length = stop.length.value_or(
        std::hypot(stop.at.x - prev.node_position->x, stop.at.y - prev.node_position->y));
    Edge e;
    e.edge_id = edge_id(prev.node_id, stop.at.node_id);
    e.sequence_id = prev.sequence_id + 1;
    e.released = released;
    e.start_node_id = prev.node_id;
    e.end_node_id = stop.at.node_id;
    e.length = length;
    Node n = make_node(stop.at, prev.sequence_id + 2, map_id, deviation);
    n.released = released;
    if (!stop.description.empty()) n.node_description = stop.description;
    if (stop.pick) {
      if (stop.action_id.empty())
        return Error{fmt::format("order: pick at {} has no action id", stop.at.node_id)};
      if (!action_ids.insert(stop.action_id).second)
        return Error{fmt::format("order: action id {} is used twice", stop.action_id)};
      n.actions.push_back(wait_for_trigger(stop.action_id));
      released = false;  // everything after the first pick is horizon
    }
    edges.push_back(std::move(e));
    nodes.push_back(std::move(n));
  }
  return Status::Ok();
}

}  // namespace

std::string fiducial_node_id(uint32_t fiducial) { return fmt::format("F{}", fiducial); }

std::string edge_id(std::string_view from_node, std::string_view to_node) {
  return fmt::format("e-{}-{}", from_node, to_node);
}

Action wait_for_trigger(const std::string& action_id) {
  Action a;
  a.action_type = std::string(kWaitForTrigger);
  a.action_id = action_id;
  a.blocking_type = BlockingType::kHard;  // the robot stays on the node
  a.action_parameters.push_back({"triggerType", "pickerConfirm"});
  return a;
}

Action trigger_action(const std::string& trigger_action_id, const std::string& wait_action_id) {
  Action a;
  a.action_type = std::string(kTriggerAction);
  a.action_id = trigger_action_id;
  a.blocking_type = BlockingType::kNone;
  a.action_parameters.push_back({"actionId", wait_action_id});
  return a;
}

Action cancel_order(const std::string& action_id) {
  return simple_instant("cancelOrder", action_id);
}

Action simple_instant(std::string_view action_type, const std::string& action_id) {
  Action a;
  a.action_type = std::string(action_type);
  a.action_id = action_id;
  a.blocking_type = BlockingType::kNone;
  return a;
}

Result<Order> build_order(const OrderSpec& spec) {
  if (spec.order_id.empty()) return Error{"order: empty order id"};
  if (spec.start.node_id.empty()) return Error{"order: the start node has an empty node id"};
  Order o;
  o.order_id = spec.order_id;
  o.order_update_id = spec.order_update_id;
  o.nodes.push_back(make_node(spec.start, 0, spec.map_id, spec.allowed_deviation_xy));
  std::set<std::string> action_ids;
  const Status st = append_stops(o.nodes, o.edges, spec.stops, spec.map_id,
                                 spec.allowed_deviation_xy, action_ids);
  if (!st) return st.error();
  return o;
}

std::optional<Node> decision_point(const Order& order) {
  std::optional<Node> last;
  for (const auto& n : order.nodes) {
    if (!n.released) break;
    last = n;
  }
  return last;
}

Result<Order> build_update(const Order& current, const std::vector<Stop>& remaining,
                           double allowed_deviation_xy) {
  const std::optional<Node> stitch = decision_point(current);
  if (!stitch)
    return Error{
        fmt::format("order {}: no released node to stitch an update to", current.order_id)};
  if (!stitch->node_position)
    return Error{fmt::format("order {}: decision point {} has no position", current.order_id,
                             stitch->node_id)};
  Order o;
  o.header = current.header;
  o.order_id = current.order_id;
  o.order_update_id = current.order_update_id + 1;
  o.nodes.push_back(*stitch);  // unchanged, actions included (6.6.2)
  std::set<std::string> action_ids;
  for (const auto& a : stitch->actions) action_ids.insert(a.action_id);
  const Status st = append_stops(o.nodes, o.edges, remaining, stitch->node_position->map_id,
                                 allowed_deviation_xy, action_ids);
  if (!st) return st.error();
  return o;
}

}  // namespace fleetpick::vda5050
