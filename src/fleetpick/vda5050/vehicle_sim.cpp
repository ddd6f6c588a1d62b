#include "fleetpick/vda5050/vehicle_sim.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace fleetpick::vda5050 {

namespace {
constexpr size_t kMaxInstantStates = 32;

bool terminal(ActionStatus s) { return s == ActionStatus::kFinished || s == ActionStatus::kFailed; }
}  // namespace

VehicleSim::VehicleSim(VehicleConfig config) : config_(std::move(config)) {
  x_ = config_.start.x;
  y_ = config_.start.y;
  theta_ = config_.start.theta;
  from_x_ = x_;
  from_y_ = y_;
  last_node_id_ = config_.start.node_id;
}

VehicleSim::ActionSlot* VehicleSim::find_action(const std::string& action_id) {
  for (auto& a : actions_) {
    if (a.action.action_id == action_id) return &a;
  }
  return nullptr;
}

void VehicleSim::set_status(ActionSlot& slot, ActionStatus status, std::string result) {
  if (slot.status == status && slot.result == result) return;
  slot.status = status;
  slot.result = std::move(result);
  changed_ = true;
}

void VehicleSim::reject(std::string_view type, std::string description) {
  VehicleError e;
  e.error_type = std::string(type);
  e.error_level = ErrorLevel::kWarning;
  e.error_description = std::move(description);
  errors_.push_back(std::move(e));
  if (errors_.size() > 8) errors_.erase(errors_.begin());
  changed_ = true;
}

void VehicleSim::add_error(VehicleError error) {
  errors_.push_back(std::move(error));
  changed_ = true;
}

bool VehicleSim::node_actions_done(uint32_t sequence_id) const {
  for (const auto& a : actions_) {
    if (!a.instant && a.node_sequence == sequence_id &&
        a.action.blocking_type != BlockingType::kNone && !terminal(a.status))
      return false;
  }
  return true;
}

void VehicleSim::arrive(const Node& node, Millis) {
  if (node.node_position) {
    x_ = node.node_position->x;
    y_ = node.node_position->y;
    if (node.node_position->theta) theta_ = *node.node_position->theta;
  }
  last_node_id_ = node.node_id;
  last_node_sequence_id_ = node.sequence_id;
  odometer_ = 0;
  from_x_ = x_;
  from_y_ = y_;
  for (auto& a : actions_) {
    if (a.instant || a.node_sequence != node.sequence_id || a.status != ActionStatus::kWaiting)
      continue;
    set_status(a, a.action.action_type == kWaitForTrigger ? ActionStatus::kRunning
                                                          : ActionStatus::kFinished);
  }
  changed_ = true;
  if (cancel_pending_) finish_cancel();
}

void VehicleSim::finish_cancel() {
  nodes_.clear();
  edges_.clear();
  cancel_pending_ = false;
  if (ActionSlot* c = find_action(cancel_action_id_)) set_status(*c, ActionStatus::kFinished);
  driving_ = false;
  changed_ = true;
}

bool VehicleSim::on_order(const Order& order, Millis now) {
  if (order.nodes.empty() || order.edges.size() + 1 != order.nodes.size()) {
    reject("validationError", "order has no nodes or not one edge fewer than nodes");
    return false;
  }
  const Node& first = order.nodes.front();
  if (order.order_id != order_id_ || order_id_.empty()) {
    // A new order: only when none runs (Figure 8, step 3).
    bool busy = !nodes_.empty() || cancel_pending_;
    for (const auto& a : actions_) {
      if (!a.instant && !terminal(a.status)) busy = true;
    }
    if (busy) {
      reject("orderError",
             fmt::format("order {} refused: still executing order {}", order.order_id, order_id_));
      return false;
    }
    if (first.node_position) {
      const double dev =
          first.node_position->allowed_deviation_xy.value_or(config_.default_deviation_xy);
      const double d = std::hypot(first.node_position->x - x_, first.node_position->y - y_);
      if (d > std::max(dev, 1e-6)) {
        reject("noRouteError",
               fmt::format("order {}: first node {} is {:.2f} m away (allowed {:.2f} m)",
                           order.order_id, first.node_id, d, dev));
        return false;
      }
    } else if (first.node_id != last_node_id_) {
      reject("noRouteError", fmt::format("order {}: first node {} is not the vehicle's node {}",
                                         order.order_id, first.node_id, last_node_id_));
      return false;
    }
    actions_.erase(std::remove_if(actions_.begin(), actions_.end(),
                                  [](const ActionSlot& a) { return !a.instant; }),
                   actions_.end());
    errors_.clear();
    order_id_ = order.order_id;
    order_update_id_ = order.order_update_id;
    nodes_.assign(order.nodes.begin() + 1, order.nodes.end());
    edges_ = order.edges;
    for (const auto& n : order.nodes) {
      for (const auto& a : n.actions)
        actions_.push_back({a, ActionStatus::kWaiting, "", false, n.sequence_id});
    }
    for (const auto& e : order.edges) {
      for (const auto& a : e.actions)
        actions_.push_back({a, ActionStatus::kWaiting, "", false, e.sequence_id + 1});
    }
    changed_ = true;
    arrive(first, now);
    return true;
  }

  // The same order: an update (Figure 8, steps 5-7).
  if (order.order_update_id < order_update_id_) {
    reject("orderUpdateError", fmt::format("order {} update {} is older than {}", order.order_id,
                                           order.order_update_id, order_update_id_));
    return false;
  }
  if (order.order_update_id == order_update_id_) return true;  // a duplicate
  // The decision point: the last released node still ahead, or the last
  // node reached.
  std::string dp_id = last_node_id_;
  uint32_t dp_seq = last_node_sequence_id_;
  for (const auto& n : nodes_) {
    if (!n.released) break;
    dp_id = n.node_id;
    dp_seq = n.sequence_id;
  }
  if (first.node_id != dp_id || first.sequence_id != dp_seq) {
    reject("orderUpdateError",
           fmt::format("order {} update {}: first node {}/{} is not the decision point {}/{}",
                       order.order_id, order.order_update_id, first.node_id, first.sequence_id,
                       dp_id, dp_seq));
    return false;
  }
  // Replace the horizon.
  nodes_.erase(
      std::remove_if(nodes_.begin(), nodes_.end(), [](const Node& n) { return !n.released; }),
      nodes_.end());
  edges_.erase(
      std::remove_if(edges_.begin(), edges_.end(), [](const Edge& e) { return !e.released; }),
      edges_.end());
  actions_.erase(std::remove_if(actions_.begin(), actions_.end(),
                                [dp_seq](const ActionSlot& a) {
                                  return !a.instant && a.node_sequence > dp_seq &&
                                         a.status == ActionStatus::kWaiting;
                                }),
                 actions_.end());
  for (size_t i = 1; i < order.nodes.size(); ++i) {
    nodes_.push_back(order.nodes[i]);
    for (const auto& a : order.nodes[i].actions)
      actions_.push_back({a, ActionStatus::kWaiting, "", false, order.nodes[i].sequence_id});
  }
  for (const auto& e : order.edges) {
    edges_.push_back(e);
    for (const auto& a : e.actions)
      actions_.push_back({a, ActionStatus::kWaiting, "", false, e.sequence_id + 1});
  }
  order_update_id_ = order.order_update_id;
  changed_ = true;
  return true;
}

void VehicleSim::on_instant_actions(const InstantActions& m, Millis now) {
  for (const auto& a : m.actions) {
    // A command sent again (QoS 0 over a lossy link) is the same action: its
    // state goes on, not a second entry that never ends.
    if (std::any_of(actions_.begin(), actions_.end(), [&](const ActionSlot& known) {
          return known.instant && known.action.action_id == a.action_id;
        }))
      continue;
    actions_.push_back({a, ActionStatus::kWaiting, "", true, 0});
    const size_t at = actions_.size() - 1;
    const auto done = [this, at](ActionStatus s, std::string why = "") {
      set_status(actions_[at], s, std::move(why));
    };
    if (a.action_type == "cancelOrder") {
      // Running means nodes left or order actions not ended (a wait on the
      // last node counts).
      bool active = !nodes_.empty() || cancel_pending_;
      for (const auto& o : actions_) active |= !o.instant && !terminal(o.status);
      if (!active) {
        reject("noOrderToCancel", "cancelOrder: the vehicle has no order");
        done(ActionStatus::kFailed, "no order to cancel");
        continue;
      }
      for (auto& o : actions_) {
        if (!o.instant && !terminal(o.status))
          set_status(o, ActionStatus::kFailed, "order canceled");
      }
      cancel_action_id_ = a.action_id;
      const bool on_node = nodes_.empty() || !driving_;
      if (on_node) {
        finish_cancel();
      } else {
        // Stop at the next node: keep only it and the edge to it.
        nodes_.resize(1);
        edges_.resize(1);
        cancel_pending_ = true;
        done(ActionStatus::kRunning);
      }
    } else if (a.action_type == "startPause") {
      paused_ = true;
      done(ActionStatus::kFinished);
    } else if (a.action_type == "stopPause") {
      paused_ = false;
      done(ActionStatus::kFinished);
    } else if (a.action_type == "stateRequest") {
      state_request_ = true;
      done(ActionStatus::kFinished);
    } else if (a.action_type == "factsheetRequest") {
      factsheet_request_ = true;
      done(ActionStatus::kFinished);
    } else if (a.action_type == kTriggerAction) {
      std::string target;
      for (const auto& p : a.action_parameters) {
        if (p.key == "actionId" && p.value.is_string()) target = p.value.get<std::string>();
      }
      if (target.empty()) {
        done(ActionStatus::kFailed, "no actionId parameter");
      } else if (trigger(target, now)) {
        done(ActionStatus::kFinished);
      } else {
        done(ActionStatus::kFailed, fmt::format("waitForTrigger {} is not running", target));
      }
    } else {
      done(ActionStatus::kFailed, fmt::format("action type {} is not supported", a.action_type));
    }
  }
  // Bound the state: forget the oldest finished instant actions.
  size_t instant = 0;
  for (const auto& a : actions_) instant += a.instant ? 1 : 0;
  for (auto it = actions_.begin(); instant > kMaxInstantStates && it != actions_.end();) {
    if (it->instant && terminal(it->status)) {
      it = actions_.erase(it);
      --instant;
    } else {
      ++it;
    }
  }
  changed_ = true;
}

bool VehicleSim::trigger(const std::string& action_id, Millis) {
  ActionSlot* a = find_action(action_id);
  if (a == nullptr || a->instant || a->action.action_type != kWaitForTrigger ||
      a->status != ActionStatus::kRunning)
    return false;
  set_status(*a, ActionStatus::kFinished);
  return true;
}

std::vector<std::string> VehicleSim::waiting_triggers() const {
  std::vector<std::string> out;
  for (const auto& a : actions_) {
    if (!a.instant && a.action.action_type == kWaitForTrigger && a.status == ActionStatus::kRunning)
      out.push_back(a.action.action_id);
  }
  return out;
}

void VehicleSim::advance(Millis now) {
  if (!advanced_once_) {
    advanced_once_ = true;
    last_advance_ = now;
    return;
  }
  double budget = to_seconds(now - last_advance_);
  last_advance_ = now;
  bool moved = false;
  while (budget > 0 && !paused_ && !nodes_.empty()) {
    if (!node_actions_done(last_node_sequence_id_)) break;
    const Node& target = nodes_.front();
    if (!target.released || edges_.empty() || !edges_.front().released) break;
    const Edge& edge = edges_.front();
    double speed = config_.speed;
    if (edge.max_speed && *edge.max_speed > 0) speed = std::min(speed, *edge.max_speed);
    if (speed <= 0 || !target.node_position) break;
    // The edge runs from where the vehicle last stood on a node to the
    // target. An edge `length` longer than the straight line (the grid
    // route's corners) is driven in length/speed, the position moved along
    // the straight line by the fraction of the length covered.
    const double dx = target.node_position->x - from_x_, dy = target.node_position->y - from_y_;
    const double straight = std::hypot(dx, dy);
    const double length = edge.length && *edge.length > straight ? *edge.length : straight;
    const double remaining = std::max(0.0, length - odometer_);
    const double step = speed * budget;
    if (straight > 1e-9) theta_ = std::atan2(dy, dx);
    moved = true;
    // 1e-9 m: the sum of many small steps must not leave a vehicle a
    // rounding error short of its node.
    if (step >= remaining - 1e-9) {
      budget = std::max(0.0, budget - remaining / speed);
      odometer_ += remaining;
      battery_used_m_ += remaining;
      const Node reached = target;
      nodes_.erase(nodes_.begin());
      edges_.erase(edges_.begin());
      arrive(reached, now);
    } else {
      odometer_ += step;
      battery_used_m_ += step;
      const double f = length > 1e-9 ? odometer_ / length : 1.0;
      x_ = from_x_ + dx * f;
      y_ = from_y_ + dy * f;
      budget = 0;
    }
  }
  // Driving means still on the way: not standing at a node after arriving.
  bool on_the_way = moved && !nodes_.empty() && node_actions_done(last_node_sequence_id_) &&
                    nodes_.front().released && !paused_;
  if (on_the_way && nodes_.front().node_position) {
    on_the_way = std::hypot(nodes_.front().node_position->x - x_,
                            nodes_.front().node_position->y - y_) > 1e-9;
  }
  if (on_the_way != driving_) {
    driving_ = on_the_way;
    changed_ = true;
  }
}

State VehicleSim::state() const {
  State s;
  s.order_id = order_id_;
  s.order_update_id = order_update_id_;
  s.last_node_id = last_node_id_;
  s.last_node_sequence_id = last_node_sequence_id_;
  s.driving = driving_;
  s.paused = paused_;
  s.new_base_request = false;
  s.distance_since_last_node = odometer_;
  for (const auto& n : nodes_) {
    NodeState ns{n.node_id, n.sequence_id, n.released, std::nullopt};
    if (n.node_position)
      ns.node_position =
          NodePosition{n.node_position->x, n.node_position->y, n.node_position->theta,
                       std::nullopt,       std::nullopt,       n.node_position->map_id};
    s.node_states.push_back(std::move(ns));
  }
  for (const auto& e : edges_) s.edge_states.push_back({e.edge_id, e.sequence_id, e.released});
  s.agv_position = AgvPosition{x_, y_, theta_, config_.map_id, true, 1.0};
  const double v = driving_ ? config_.speed : 0.0;
  s.velocity = Velocity{v * std::cos(theta_), v * std::sin(theta_), 0.0};
  for (const auto& a : actions_) {
    ActionState as;
    as.action_id = a.action.action_id;
    as.action_type = a.action.action_type;
    as.action_status = a.status;
    if (!a.result.empty()) as.result_description = a.result;
    s.action_states.push_back(std::move(as));
  }
  const double charge =
      std::max(5.0, 100.0 - battery_used_m_ / 1000.0 * config_.battery_percent_per_km);
  s.battery_state = BatteryState{charge, false, std::nullopt, std::nullopt};
  s.errors = errors_;
  return s;
}

bool VehicleSim::take_changed() { return std::exchange(changed_, false); }
bool VehicleSim::take_factsheet_request() { return std::exchange(factsheet_request_, false); }
bool VehicleSim::take_state_request() { return std::exchange(state_request_, false); }

}  // namespace fleetpick::vda5050
