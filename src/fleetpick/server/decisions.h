// The runtime's record of what it decided and what happened: each call
// writes one structured log line (log.h) and publishes one event on the hub
// (event_hub.h), from the same values, so the log and the live stream never
// disagree. Skips, assignments, dispatches, confirmed picks and shorts log at
// info; robot and order state changes at debug (they are frequent); the
// periodic snapshot is published only, twice: as a snapshot event (whole
// views) and as a fleet event (the same in compact columns, for dashboards).
//
// Event payloads are the JSON objects documented under components/schemas/
// *Event in docs/api/openapi.yaml.
//
// Thread safety: calls may come from any thread; the logger and hub are.
#pragma once

#include <spdlog/spdlog.h>

#include <string>
#include <vector>

#include "fleetpick/server/event_hub.h"
#include "fleetpick/server/site_service.h"

namespace fleetpick::server {

struct CandidateScore {
  FiducialId fiducial;
  double score = 0;
};

// A robot left `from` before being served, for `to` (dwell/policy.h SkipTo).
struct SkipDecision {
  Millis at{0};
  RobotId robot;
  std::string robot_label;
  Location from, to;
  Millis dwell{0};
  Millis max_dwell{0};  // the limit in force
  NextItemRule rule = NextItemRule::kPickerRobotRatio;
  std::string reason;  // e.g. "max_dwell reached, no picker en route"
  std::vector<CandidateScore> candidates;
};

// An order set given to a robot at induction.
struct OrderSetAssigned {
  Millis at{0};
  RobotId robot;
  std::string robot_label;
  std::vector<OrderId> orders;
  int stops = 0;
};

struct PickerDispatched {
  Millis at{0};
  PickerId picker;
  std::string picker_label;
  RobotId robot;
  std::string robot_label;
  double walk_m = 0;
  std::string reason;  // e.g. "nearest", "longest_waiting"
};

struct PickConfirmed {
  Millis at{0};
  PickerId picker;
  RobotId robot;
  LineId line;
  OrderId order;
  std::string sku;
  int64_t quantity = 0;
  Millis dwell{0};  // the robot's wait at this stop until served
};

struct ShortReported {
  Millis at{0};
  PickerId picker;
  RobotId robot;
  LineId line;
  OrderId order;
  std::string sku;
  int64_t quantity = 0;
  int64_t picked_quantity = 0;
  std::string reason;
};

struct RobotStateChanged {
  Millis at{0};
  RobotId robot;
  std::string robot_label;
  RobotState from = RobotState::kIdle, to = RobotState::kIdle;
};

struct OrderStateChanged {
  Millis at{0};
  OrderId order;
  std::string external_id;
  OrderState from = OrderState::kQueued, to = OrderState::kQueued;
  // Of a packed (or cancelled) order: its short lines and the units they
  // lacked (0 when it is complete), so that a WMS need not read the order to
  // see it ship short.
  int lines_short = 0;
  int64_t units_short = 0;
};

struct SiteSnapshot {
  Millis at{0};
  Kpis kpis;
  std::vector<RobotView> robots;
  std::vector<PickerView> pickers;
};

// The FleetEvent payload of a snapshot (docs/api/openapi.yaml): robots and
// pickers in columns, in id order. Pure.
std::string fleet_json(const SiteSnapshot& snapshot);

class DecisionRecorder {
 public:
  DecisionRecorder(spdlog::logger& logger, EventHub& hub) : logger_(logger), hub_(hub) {}

  void record(const SkipDecision& skip);
  void record(const OrderSetAssigned& assignment);
  void record(const PickerDispatched& dispatch);
  void record(const PickConfirmed& pick);
  void record(const ShortReported& report);
  void record(const RobotStateChanged& change);
  void record(const OrderStateChanged& change);
  void record(const SiteSnapshot& snapshot);

 private:
  spdlog::logger& logger_;
  EventHub& hub_;
};

}  // namespace fleetpick::server
