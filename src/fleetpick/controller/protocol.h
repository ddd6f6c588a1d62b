// The controller's protocol: the events a world reports (each handled at a
// time `now` the world stamps it with) and the commands the controller emits
// in reply. A world applies the commands of one event in the order given;
// applying one may produce further events (a robot queued at a free lane is
// at the induction station at once), which the world reports before it
// applies the next command.
//
// Ids are the world's: RobotId, PickerId and OrderId values are dense indices
// chosen by whoever creates the entities (core/ids.h); LineId values are the
// controller's (dense, in the order lines were received). Sites are SiteModel
// sites (site/site_model.h).
//
// Timers are the controller's own: SetTimer asks the world to report
// TimerFired{key} at `at` (not before); a later SetTimer with the same key
// replaces it, CancelTimer withdraws it. A timer that fires after it was
// replaced or cancelled (a race on a live site) is ignored.
#pragma once

#include <cstdint>
#include <optional>
#include <type_traits>
#include <variant>
#include <vector>

#include "fleetpick/core/ids.h"
#include "fleetpick/core/time.h"
#include "fleetpick/dwell/policy.h"
#include "fleetpick/orders/order.h"
#include "fleetpick/site/site_model.h"

namespace fleetpick::controller {

enum class TimerKind : uint8_t {
  kDwellCheck,          // ask the dwell policy (first_check, then each recheck)
  kVisibilityFallback,  // a robot nobody saw: any free picker may be sent
};
struct TimerKey {
  TimerKind kind = TimerKind::kDwellCheck;
  RobotId robot;
  friend bool operator==(const TimerKey&, const TimerKey&) = default;
};

// ------------------------------------------------------------------ events --

// The WMS released an order to the queue. order.id is new; order.release is
// not read (the queue orders by priority, then by `now`, then by id).
// `for_robot`: the order is that robot's alone (a restart recovering an
// order whose picked units are in that robot's totes): it takes it, ahead
// of the queue, at its next induction, where its open lines (none: straight
// to packing) become its tour. Such an order cannot be cancelled while that
// robot is in service. Refused for a robot the controller does not know.
struct OrderReceived {
  Order order;
  std::optional<RobotId> for_robot = std::nullopt;
};
// Orders the WMS holds back (a saturated site, pull release): the controller
// moves them into its queue one at a time, in the given order, keeping
// robots x totes_per_robot orders queued. An order enters the queue when it
// is moved; it counts as received then.
struct BacklogReceived {
  std::vector<Order> orders;
};
// Refused unless the order is queued and no robot's, or is held by a robot
// out of service (on board with a unit picked, or queued for it by a
// restart): a robot that never comes back must not hold orders for ever.
// The held order leaves that robot, which no longer serves or packs it.
struct OrderCancelled {
  OrderId order;
};
// A new priority (reorders the queue while the order is queued) and/or due
// time. Refused for a packed or cancelled order.
struct OrderChanged {
  OrderId order;
  std::optional<int> priority;
  std::optional<Millis> due;  // Millis{0}: no due time
};

// A robot joins the fleet, parked at an induction station with no work:
// `site` (nullopt: the layout's first induction station, SiteModel::
// induction_site()).
struct RobotIdle {
  RobotId robot;
  std::optional<SiteId> site = std::nullopt;
};
// A robot the controller queued for induction reached a free induction lane:
// it is given an order set (LoadOrderSet) or, if the queue ran dry, parked.
struct RobotAtInduction {
  RobotId robot;
};
// Its totes are loaded: it sets off (DriveTo its first stop, or packing).
struct InductionDone {
  RobotId robot;
};
// A robot reached the site it was sent to by DriveTo.
struct RobotArrived {
  RobotId robot;
  SiteId site;
};
// Unloaded at packing: its orders are packed; it returns to induction.
struct RobotUnloaded {
  RobotId robot;
};
// A robot left the stop it dwelt at without service and without being told
// to (an operator moved it, a fault): handled as a skip of that stop, which
// goes last in its sequence.
struct RobotLeft {
  RobotId robot;
};

// A picker starts work in a zone (ZoneId{0} unless awareness is kZone),
// standing at `site` (the site nearest to where it stands); unknown: taken
// to be at the induction station until it is first sent somewhere.
struct PickerLoggedIn {
  PickerId picker;
  ZoneId zone;
  std::optional<SiteId> site;
};
// Refused while the picker is picking. A robot it was walking to waits for
// another picker.
struct PickerLoggedOut {
  PickerId picker;
};
// A logged-in picker's zone changes (a supervisor's reassignment). A busy
// picker finishes its task where it is; the new zone decides its next one.
// An idle picker may be sent at once to a robot waiting in its new zone.
struct PickerZoneChanged {
  PickerId picker;
  ZoneId zone;
};
// A position report for an idle picker (a site with a position feed, a
// picker who walked off by itself, or the simulator's patrolling pickers):
// it stands at `site` now, and is directed, as when it becomes free, to a
// waiting robot it now knows of (with visibility awareness, one it can see
// from there). Refused for a picker walking or picking (the WorldView tracks
// those).
struct PickerSeen {
  PickerId picker;
  SiteId site;
};
// The picker reached where it was sent: the robot (picking starts), or the
// end of the walk it was finishing after a StandBy.
struct PickerArrived {
  PickerId picker;
};
// Every open line of the stop the picker serves was picked in full.
// `then_logs_out`: the picker leaves with this stop (a staff member called
// back to its station, a shift's end), so it is sent to no other robot: as
// StopServed then PickerLoggedOut, without a dispatch that is undone at once.
struct StopServed {
  PickerId picker;
  bool then_logs_out = false;
};
// One line of that stop was picked in full.
struct LineConfirmed {
  PickerId picker;
  LineId line;
};
// One line of that stop was short: fewer units found than ordered
// (0 <= picked_quantity < quantity). The order goes on without them.
struct LineShort {
  PickerId picker;
  LineId line;
  int64_t picked_quantity = 0;
};
struct TimerFired {
  TimerKey key;
};
// A robot can no longer work (its connection is lost, a fatal error, an
// operator took it off the floor). Every order on it that still has open
// lines and no unit picked yet goes back to the queue, ahead of orders
// received after it, announced by RobotTakenOut; a picker walking to it is
// sent elsewhere; it is given no work until RobotBackInService. Orders with
// a unit picked stay on it, whether lines are open or not (the goods are in
// its totes, and another robot would fill another tote for the same order):
// when it is back it serves their open lines and unloads them at packing. A
// robot being picked is taken out once that stop is served (the picker
// finishes the totes in front of them). Refused for a robot already out (or
// about to be).
struct RobotOutOfService {
  RobotId robot;
};
// It works again, standing at `site` (nullopt: where it was last known to
// be): with orders it still carries, it drives on to their open lines (a
// tour from where it stands) and then to packing; else to induction.
// Refused unless it is out of service (a robot still being picked when it
// was taken out simply stays in service).
struct RobotBackInService {
  RobotId robot;
  std::optional<SiteId> site;
};

// A restart hands over what a robot's totes still hold of orders cancelled
// before it (the controller need not know those orders). Each fills a tote
// until the robot unloads it at packing: an order set takes that many
// orders fewer. Parked with no order queued for it alone, the robot drives
// to packing at once; on its way to induction it goes there instead if no
// order waits; with orders, their tour ends there; out of service, it goes
// once back (as for an order cancelled while it was out). Refused for a
// robot the controller does not know, one whose totes are loaded already
// (inducting, on a tour, at packing, or out of service with an order set:
// they may all be full), for no orders, for an order named twice (or
// already aboard), and for an order it knows that is not cancelled.
struct CancelledUnitsAboard {
  RobotId robot;
  std::vector<OrderId> orders;
};

using Event = std::variant<OrderReceived, BacklogReceived, OrderCancelled, OrderChanged, RobotIdle,
                           RobotAtInduction, InductionDone, RobotArrived, RobotUnloaded, RobotLeft,
                           PickerLoggedIn, PickerLoggedOut, PickerSeen, PickerArrived, StopServed,
                           LineConfirmed, LineShort, TimerFired, RobotOutOfService,
                           RobotBackInService, CancelledUnitsAboard, PickerZoneChanged>;

template <typename T, typename Variant>
struct IsAlternativeOf : std::false_type {};
template <typename T, typename... Ts>
struct IsAlternativeOf<T, std::variant<Ts...>>
    : std::bool_constant<(std::is_same_v<T, Ts> || ...)> {};
// One of the Event types above.
template <typename T>
concept EventType = IsAlternativeOf<T, Event>::value;

// ---------------------------------------------------------------- commands --

enum class Destination : uint8_t { kStop, kPacking, kInduction };

// Drive to `site`; report RobotArrived there.
struct DriveTo {
  RobotId robot;
  SiteId site;
  Destination destination = Destination::kStop;
};
// Leave the current stop now, unserved (a skip). A DriveTo follows. The
// picker that was walking to the robot, if any, gets its own command.
struct LeaveStop {
  RobotId robot;
  SiteId site;
  std::optional<PickerId> picker_en_route;
};
// Join the induction queue (from parking, or on arrival); report
// RobotAtInduction when a lane takes it.
struct QueueForInduction {
  RobotId robot;
};
// No work: stay parked at induction (out of the queue, no lane used).
struct Park {
  RobotId robot;
};
// Load these orders (one tote each) and report InductionDone.
struct LoadOrderSet {
  RobotId robot;
  std::vector<OrderId> orders;
};
// Walk to `robot`, which waits at `site`, now (a picker already walking is
// turned round). Report PickerArrived.
struct SendPicker {
  PickerId picker;
  RobotId robot;
  SiteId site;
};
// No robot for this picker: finish the walk in progress, if any (report
// PickerArrived at its end), then wait.
struct StandBy {
  PickerId picker;
};
// The picker is at the robot: pick the lines of its stop (Controller::task);
// report StopServed, or each line with LineConfirmed / LineShort.
struct StartPicking {
  PickerId picker;
  RobotId robot;
};
struct SetTimer {
  TimerKey key;
  Millis at{0};
};
struct CancelTimer {
  TimerKey key;
};
// A notice, for logs and counters; nothing to do: the dwell policy was asked
// about `robot` at `site` (a LeaveStop in the same reply means it skipped).
// A candidate the policy weighed for a skip, with its score under the rule
// (higher is better; for expected_gain, the time in seconds it expects the
// skip to save, negative where it would lose).
struct CandidateScore {
  SiteId site;
  double score = 0;
};
struct PolicyDecision {
  bool skipped = false;
  std::optional<SiteId> chosen;  // skipped: the stop it goes to
  Millis max_dwell{0};           // the limit in force (adaptive or fixed)
  NextItemRule rule = NextItemRule::kPickerRobotRatio;
  // Skipped: every other remaining stop, in the old sequence order. Empty
  // when it keeps waiting (computing them costs a region count per stop).
  std::vector<CandidateScore> candidates;
};
// The names the live runtime uses for the two.
using CandidateScoreInfo = CandidateScore;
using PolicyDecisionInfo = PolicyDecision;
struct PolicyAsked {
  RobotId robot;
  SiteId site;
  std::optional<PickerId> picker_en_route;
  PolicyDecision decision;
};

// A notice, for the books and the order store; nothing for a robot to do:
// RobotOutOfService took effect for `robot` (at once, or once the stop it
// was being picked at was served). `requeued`: the orders of its order set
// that went back to the queue, in order-set order (it carries them no
// longer); the others, all picked, stay on it.
struct RobotTakenOut {
  RobotId robot;
  std::vector<OrderId> requeued;
  // The orders it keeps: each has a unit in its totes (or no open line), and
  // waits for it to come back.
  std::vector<OrderId> kept = {};
};

using Command =
    std::variant<DriveTo, LeaveStop, QueueForInduction, Park, LoadOrderSet, SendPicker, StandBy,
                 StartPicking, SetTimer, CancelTimer, PolicyAsked, RobotTakenOut>;

}  // namespace fleetpick::controller
