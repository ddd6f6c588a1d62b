#include "fleetpick/vda5050/state_tracker.h"

#include <cmath>
#include <set>
#include <utility>

#include "fleetpick/vda5050/codec.h"

namespace fleetpick::vda5050 {

void StateTracker::expect_order(std::string order_id, uint32_t order_update_id) {
  expected_ = std::make_pair(std::move(order_id), order_update_id);
}

void StateTracker::resync() { resync_ = true; }

bool StateTracker::has_fatal_error() const {
  if (!last_) return false;
  for (const auto& e : last_->errors) {
    if (e.error_level == ErrorLevel::kFatal) return true;
  }
  return false;
}

Result<std::vector<TrackerEvent>> StateTracker::fold_payload(std::string_view payload) {
  auto state = parse_state(payload);
  if (!state) {
    ++rejected_;
    return state.error();
  }
  return fold(*state);
}

std::vector<TrackerEvent> StateTracker::fold(const State& s) {
  std::vector<TrackerEvent> out;
  const bool fresh = resync_ || !last_;
  if (!fresh && s.header.header_id <= last_->header.header_id) {
    ++stale_;
    return out;
  }
  resync_ = false;
  ++folded_;
  const State* prev = fresh ? nullptr : &*last_;

  // Order identity first: the events after it refer to the order reported.
  const bool same_order = prev != nullptr && prev->order_id == s.order_id;
  if (prev == nullptr || !same_order || prev->order_update_id != s.order_update_id) {
    if (expected_ && expected_->first == s.order_id && expected_->second == s.order_update_id) {
      out.push_back(OrderAccepted{s.order_id, s.order_update_id});
      expected_.reset();
    } else {
      out.push_back(OrderChanged{s.order_id, s.order_update_id});
    }
  }

  // Nodes passed since the previous state, then the new last node.
  if (prev == nullptr || !same_order || prev->last_node_id != s.last_node_id ||
      prev->last_node_sequence_id != s.last_node_sequence_id) {
    if (prev != nullptr && same_order && s.last_node_sequence_id > prev->last_node_sequence_id) {
      for (const auto& n : prev->node_states) {
        if (n.sequence_id > prev->last_node_sequence_id && n.sequence_id < s.last_node_sequence_id)
          out.push_back(NodeReached{s.order_id, n.node_id, n.sequence_id});
      }
    }
    if (!s.last_node_id.empty())
      out.push_back(NodeReached{s.order_id, s.last_node_id, s.last_node_sequence_id});
  }

  // Action states by id.
  std::map<std::string, const ActionState*> before;
  if (prev != nullptr) {
    for (const auto& a : prev->action_states) before[a.action_id] = &a;
  }
  for (const auto& a : s.action_states) {
    const auto it = before.find(a.action_id);
    if (it != before.end() && it->second->action_status == a.action_status) continue;
    ActionChanged c;
    c.action_id = a.action_id;
    c.action_type = a.action_type.value_or("");
    if (it != before.end()) c.from = it->second->action_status;
    c.to = a.action_status;
    c.result_description = a.result_description.value_or("");
    out.push_back(std::move(c));
  }

  // Errors by (type, level): raised when new, cleared when gone.
  std::set<std::pair<std::string, int>> had, has;
  if (prev != nullptr) {
    for (const auto& e : prev->errors) had.insert({e.error_type, static_cast<int>(e.error_level)});
  }
  for (const auto& e : s.errors) {
    const std::pair<std::string, int> key{e.error_type, static_cast<int>(e.error_level)};
    has.insert(key);
    if (!had.count(key)) out.push_back(ErrorRaised{e});
  }
  for (const auto& key : had) {
    if (!has.count(key)) out.push_back(ErrorCleared{key.first});
  }

  if (prev == nullptr || prev->driving != s.driving) out.push_back(DrivingChanged{s.driving});
  const bool paused = s.paused.value_or(false);
  if (prev == nullptr || prev->paused.value_or(false) != paused)
    out.push_back(PausedChanged{paused});
  // Against the charge last reported, so a slow drain still crosses 1 point.
  if (prev == nullptr || reported_charging_ != s.battery_state.charging ||
      std::fabs(reported_charge_ - s.battery_state.battery_charge) >= 1.0) {
    out.push_back(BatteryChanged{s.battery_state.battery_charge, s.battery_state.charging});
    reported_charge_ = s.battery_state.battery_charge;
    reported_charging_ = s.battery_state.charging;
  }
  last_ = s;
  return out;
}

}  // namespace fleetpick::vda5050
