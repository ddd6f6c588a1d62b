// One simulated VDA 5050 vehicle, as `fleetpick agv-sim` runs it: the
// vehicle side of the protocol without any I/O (the command owns the MQTT
// client, the clock and the simulated picker).
//
//   VehicleSim v(config);
//   v.on_order(order, now);               // accept or reject per 6.6.2
//   v.on_instant_actions(actions, now);   // cancelOrder, pause, trigger, ...
//   v.advance(now);                       // drive: straight lines between nodes
//   if (v.take_changed()) publish(v.state());
//
// Driving: from node to node along each edge's straight line at
// config.speed (m/s, capped by the edge's maxSpeed), only over released
// nodes and edges. An edge whose `length` is longer than the straight line
// (the master gives the grid route's length) takes length/speed to drive,
// so a vehicle's travel times match the twin's routes; the position moves
// along the straight line by the fraction of the length covered, and
// distanceSinceLastNode counts along the length. The vehicle stops at the
// decision point (the last released node) until an order update releases
// more. On arriving at a node it runs the node's actions: waitForTrigger
// stays RUNNING until triggered (trigger(), or the instant action
// fleetpick.trigger naming its actionId), any other action finishes at once.
// HARD/SOFT actions hold the vehicle on the node until they end.
//
// Orders (6.6.2, Figure 8): a new orderId is accepted when the vehicle has
// no order running and stands within the first node's allowed deviation; an
// update (same orderId, higher orderUpdateId) when its first node is the
// current decision point (same nodeId and sequenceId): the horizon is
// replaced; an equal orderUpdateId is a duplicate and ignored; anything else
// is rejected with an error in the state (errorType orderError /
// orderUpdateError, level WARNING) and the current order kept.
// cancelOrder: waiting and running actions FAIL, the vehicle stops at the
// next node (cancelOrder RUNNING until then, then FINISHED) and holds no
// nodes or edges; its orderId stays in the state.
//
// Time is the caller's Millis (the command scales wall time by --speed).
// Deterministic: no clock and no randomness inside.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "fleetpick/core/time.h"
#include "fleetpick/vda5050/messages.h"
#include "fleetpick/vda5050/order_builder.h"

namespace fleetpick::vda5050 {

struct VehicleConfig {
  std::string manufacturer;
  std::string serial_number;
  std::string map_id = "site";
  double speed = 1.0;  // m/s
  Waypoint start;      // where it stands at power-on (node_id may be "")
  double battery_percent_per_km = 5.0;
  double default_deviation_xy = 0.5;  // metres, when a node gives none
};

class VehicleSim {
 public:
  explicit VehicleSim(VehicleConfig config);

  // Returns false (and records an error in the state) when rejected.
  bool on_order(const Order& order, Millis now);
  void on_instant_actions(const InstantActions& actions, Millis now);
  void advance(Millis now);

  // Confirms the RUNNING waitForTrigger `action_id`; false if it is not
  // running (the robot is not there yet, or it was triggered already).
  bool trigger(const std::string& action_id, Millis now);
  // waitForTrigger actions now RUNNING (the vehicle waits on them).
  std::vector<std::string> waiting_triggers() const;

  // The state to publish (header left to the caller).
  State state() const;
  // True once after anything in the state changed but the position.
  bool take_changed();
  // A factsheetRequest / stateRequest arrived since the last call.
  bool take_factsheet_request();
  bool take_state_request();
  void add_error(VehicleError error);

  const VehicleConfig& config() const { return config_; }
  double x() const { return x_; }
  double y() const { return y_; }
  bool has_order() const { return !nodes_.empty(); }

 private:
  struct ActionSlot {
    Action action;
    ActionStatus status = ActionStatus::kWaiting;
    std::string result;
    bool instant = false;
    uint32_t node_sequence = 0;  // the node it belongs to (order actions)
  };

  ActionSlot* find_action(const std::string& action_id);
  void arrive(const Node& node, Millis now);
  bool node_actions_done(uint32_t sequence_id) const;
  void set_status(ActionSlot& slot, ActionStatus status, std::string result = "");
  void reject(std::string_view type, std::string description);
  void finish_cancel();

  VehicleConfig config_;
  double x_ = 0, y_ = 0, theta_ = 0;
  double odometer_ = 0;             // along the edge, since the last node
  double from_x_ = 0, from_y_ = 0;  // where the current edge starts (the last node)
  double battery_used_m_ = 0;       // since power-on
  Millis last_advance_{0};
  bool advanced_once_ = false;

  std::string order_id_;
  uint32_t order_update_id_ = 0;
  std::string last_node_id_;
  uint32_t last_node_sequence_id_ = 0;
  std::vector<Node> nodes_;  // not yet reached (the first is the target)
  std::vector<Edge> edges_;  // not yet finished
  std::vector<ActionSlot> actions_;
  std::vector<VehicleError> errors_;
  bool driving_ = false;
  bool paused_ = false;
  bool cancel_pending_ = false;
  std::string cancel_action_id_;
  bool changed_ = true;
  bool factsheet_request_ = false;
  bool state_request_ = false;
};

}  // namespace fleetpick::vda5050
