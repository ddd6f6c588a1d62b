// What the controller answers about its state: plain values, copied out, so
// that a caller (the live server's HTTP threads, a test) may keep them after
// the controller moves on. Each query reflects every event handled so far.
//
// State machines (docs/server.md):
//   order  queued -> assigned -> picking -> picked -> packed; queued -> cancelled
//   line   queued -> assigned -> picking -> picked | short; picked -> packed
//          (a short line stays short)
//   robot  parked -> queued_for_induction -> inducting -> driving_to_stop ->
//          dwelling -> being_picked -> driving_to_stop ... -> driving_to_packing
//          -> at_packing -> driving_to_induction -> queued_for_induction | parked;
//          any state -> out_of_service (being_picked: once served) ->
//          driving_to_packing (still carrying finished orders) |
//          driving_to_induction
//   picker logged_out -> idle -> walking -> picking -> idle; walking ->
//          finishing_walk (its robot left; no other robot for it) -> idle
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/ids.h"
#include "fleetpick/core/time.h"
#include "fleetpick/orders/order.h"
#include "fleetpick/site/site_model.h"

namespace fleetpick::controller {

enum class OrderState : uint8_t { kQueued, kAssigned, kPicking, kPicked, kPacked, kCancelled };
// Assigned to a robot's order set and not yet packed.
inline bool on_a_robot(OrderState state) {
  return state == OrderState::kAssigned || state == OrderState::kPicking ||
         state == OrderState::kPicked;
}
enum class LineState : uint8_t { kQueued, kAssigned, kPicking, kPicked, kShort, kPacked };
enum class RobotState : uint8_t {
  kParked,
  kQueuedForInduction,
  kInducting,
  kDrivingToStop,
  kDwelling,
  kBeingPicked,
  kDrivingToPacking,
  kAtPacking,
  kDrivingToInduction,
  kOutOfService,  // RobotOutOfService: no work until RobotBackInService
};
enum class PickerState : uint8_t { kLoggedOut, kIdle, kWalking, kPicking, kFinishingWalk };

std::string_view to_string(OrderState state);
std::string_view to_string(LineState state);
std::string_view to_string(RobotState state);
std::string_view to_string(PickerState state);

struct LineView {
  LineId id;
  uint32_t index = 0;  // in its order's lines
  std::string sku;
  int64_t quantity = 0;
  LineFunction function = LineFunction::kPick;
  SiteId site;
  LineState state = LineState::kQueued;
  int64_t picked_quantity = 0;  // quantity once picked; less when short
};

struct OrderView {
  OrderId id;
  std::string external_id;
  int priority = 0;
  Millis due{0};  // 0 = none
  Millis received_at{0};
  OrderState state = OrderState::kQueued;
  std::optional<RobotId> robot;  // once assigned
  std::optional<Millis> assigned_at, packed_at;
  std::vector<LineView> lines;
};

// One line of a stop, as the world needs it to serve it.
struct StopLine {
  LineId line;
  OrderId order;
  uint32_t index = 0;  // in its order's lines
  int64_t quantity = 0;
  LineFunction function = LineFunction::kPick;
  LineState state = LineState::kAssigned;
};

// A stop: the lines of one order set at one site, served in one visit. Its
// lines one by one: Controller::stop_line (a world's hot path allocates
// nothing); all of them with their SKUs and bins: Controller::task.
struct StopView {
  SiteId site;
  FiducialId fiducial;
  int times_skipped = 0;
  int lines = 0;
  int64_t units = 0;  // over all its lines
};

// A picker's task, as a person sees it: which robot, where, and what to pick.
struct TaskLine {
  LineId line;
  OrderId order;
  std::string external_id;  // the order's
  std::string sku;
  std::string bin;  // bin location code (the first bin holding the SKU)
  int64_t quantity = 0;
  LineFunction function = LineFunction::kPick;
  LineState state = LineState::kAssigned;
};
struct Task {
  RobotId robot;
  bool at_robot = false;  // false: walking to it
  SiteId site;
  FiducialId fiducial;
  Pose pose;      // the fiducial's
  int aisle = 0;  // 0 = not in a pick aisle
  std::vector<TaskLine> lines;
};

struct RobotView {
  RobotId id;
  RobotState state = RobotState::kParked;
  // Where it is (parked, at a station, dwelling) or is driving to.
  SiteId site;
  std::vector<OrderId> orders;
  std::vector<SiteId> stops;       // remaining, the current or next one first
  SiteId packing;                  // the packing station its tour ends at
  std::optional<PickerId> picker;  // walking to it, or picking at it
  Millis dwell_start{0};           // when dwelling or being picked
  // Orders cancelled while it was out of service with units of them in its
  // totes (or handed over so by a restart, CancelledUnitsAboard): each fills
  // a tote; it takes them to packing (first, if it has no other order on
  // board or reserved for it) and they are unloaded there with its order
  // set (RobotUnloaded clears this).
  std::vector<OrderId> cancelled_aboard;
};

struct PickerView {
  PickerId id;
  PickerState state = PickerState::kLoggedOut;
  ZoneId zone;
  std::optional<RobotId> robot;      // walking to it, or picking at it
  std::optional<SiteId> heading_to;  // that robot's site
};

}  // namespace fleetpick::controller
