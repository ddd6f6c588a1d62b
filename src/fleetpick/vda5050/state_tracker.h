// Folds one vehicle's successive `state` messages into events for the
// master control (pure: no I/O, no clock).
//
//   StateTracker t;
//   t.expect_order("S17", 0);
//   for (const auto& e : t.fold(state)) ...   // NodeReached, ActionChanged, ...
//
// Ordering: headerIds of one topic rise by 1 per message (6.4). A state
// whose headerId is not above the last one folded is a duplicate or arrived
// out of order; it is ignored and counted (stale()). A vehicle that
// restarts begins again at 0, so the caller calls resync() when the
// vehicle's connection turns ONLINE; the next state is then taken as is and
// its contents are reported as if new (a resynchronisation).
//
// Node progress: when lastNodeSequenceId rises within one order, every node
// of the previous nodeStates passed on the way is reported before the new
// last node, so a lost state message does not lose a node.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/vda5050/messages.h"

namespace fleetpick::vda5050 {

struct NodeReached {
  std::string order_id;
  std::string node_id;
  uint32_t sequence_id = 0;
};
struct ActionChanged {
  std::string action_id;
  std::string action_type;           // "" if the vehicle did not say
  std::optional<ActionStatus> from;  // nullopt: first seen
  ActionStatus to = ActionStatus::kWaiting;
  std::string result_description;
};
// The vehicle reports the expected orderId / orderUpdateId (expect_order).
struct OrderAccepted {
  std::string order_id;
  uint32_t order_update_id = 0;
};
// The vehicle's orderId or orderUpdateId changed to something we did not
// expect (e.g. after its restart, or it dropped the order: "").
struct OrderChanged {
  std::string order_id;
  uint32_t order_update_id = 0;
};
struct ErrorRaised {
  VehicleError error;
};
struct ErrorCleared {
  std::string error_type;
};
struct DrivingChanged {
  bool driving = false;
};
struct PausedChanged {
  bool paused = false;
};
// Reported when the charge moves by at least 1 percentage point or charging
// flips, not on every state.
struct BatteryChanged {
  double charge = 0;
  bool charging = false;
};

using TrackerEvent =
    std::variant<NodeReached, ActionChanged, OrderAccepted, OrderChanged, ErrorRaised, ErrorCleared,
                 DrivingChanged, PausedChanged, BatteryChanged>;

class StateTracker {
 public:
  // The order (update) the master sent and waits to see confirmed.
  void expect_order(std::string order_id, uint32_t order_update_id);
  // The next state is accepted whatever its headerId (vehicle came back).
  void resync();

  std::vector<TrackerEvent> fold(const State& state);
  // Parses then folds; an Error (the codec's, naming the field) for a
  // payload that is not a valid state. Counted in rejected().
  Result<std::vector<TrackerEvent>> fold_payload(std::string_view payload);

  const std::optional<State>& last() const { return last_; }
  bool has_fatal_error() const;
  uint64_t stale() const { return stale_; }
  uint64_t rejected() const { return rejected_; }
  uint64_t folded() const { return folded_; }

 private:
  std::optional<State> last_;
  std::optional<std::pair<std::string, uint32_t>> expected_;
  bool resync_ = true;
  double reported_charge_ = 0;
  bool reported_charging_ = false;
  uint64_t stale_ = 0, rejected_ = 0, folded_ = 0;
};

}  // namespace fleetpick::vda5050
