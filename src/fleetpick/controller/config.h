// What the controller is told about how to decide: the order server (K totes
// per robot, sequencing), the dwell policy, and how pickers are directed.
// Also the two estimates the policy needs that no single event carries
// (walking and driving speed, the mean service of one stop).
//
// The scenario's `order_server.*`, `policy.*` and `pickers.*` keys map onto
// these fields one to one (sim/simulator.cpp, controller_config()).
#pragma once

#include "fleetpick/controller/station_choice.h"
#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"
#include "fleetpick/dwell/policy.h"
#include "fleetpick/orders/sequencing.h"

namespace fleetpick::controller {

// Which waiting robot a picker who becomes free is sent to.
enum class PickerDispatch { kNearest, kLongestWaiting };
// Which waiting robots a picker may be sent to: all; those in its zone;
// those it can see (within visibility_radius_m), or any once a robot has
// waited visibility_fallback.
enum class PickerAwareness { kAll, kZone, kVisibility };

struct ControllerConfig {
  int totes_per_robot = 4;  // K: orders per order set
  SequencingMethod sequencing = SequencingMethod::kNearestNeighbor2Opt;
  DwellPolicyDef policy;
  PickerDispatch dispatch = PickerDispatch::kNearest;
  PickerAwareness awareness = PickerAwareness::kAll;
  int zones = 1;  // for kZone: contiguous blocks of aisles (zones.h)
  double visibility_radius_m = 15.0;
  Millis visibility_fallback{Millis{120'000}};
  // Estimates for the policy (DwellSnapshot): how fast pickers walk and
  // robots drive, and the mean service of one stop.
  double picker_speed_mps = 1.2;
  double robot_speed_mps = 1.0;
  Millis mean_stop_service{0};
  // Which induction / packing station a robot goes to when the layout has
  // several (station_choice.h); irrelevant with one of each.
  StationRule station_rule = StationRule::kNearest;
};

// Ok, or an Error naming the first bad field and what was expected:
// totes_per_robot >= 1, zones >= 1, visibility radius finite and >= 0,
// fallback >= 0, speeds finite and > 0, mean_stop_service >= 0, and the
// policy as dwell/policy.h validate() checks it (prefixed "policy.").
Status validate(const ControllerConfig& config);

}  // namespace fleetpick::controller
