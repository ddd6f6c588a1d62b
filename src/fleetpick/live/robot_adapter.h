// The seam between the live site and a fleet of robots (`fleetpick serve
// --robots sim|vda5050`). The controller's robot commands go out through it;
// what the robots report comes back through it as controller events.
//
// The simulated fleet (--robots sim) is the robot half of sim::World, which
// the live site drives on the site clock; it speaks the controller's protocol
// directly (controller/protocol.h). A real fleet (the VDA 5050 master
// control, its own issue; live::ScriptedFleet, scripted_fleet.h, in tests)
// implements RobotAdapter, and the live site then runs the world with
// sim::RobotMode::kExternal (docs/server.md, "Robot adapters"):
//   - apply() is given every robot command (DriveTo, LeaveStop,
//     QueueForInduction, Park, LoadOrderSet, and the RobotTakenOut notice) in
//     the order the controller emitted them, stamped with the site time; it
//     must not block (publish and return). It is called under the site's
//     lock, from the site's thread or an API thread.
//   - poll() returns what the robots reported since the last call, as
//     controller events stamped with the site time they happened at, in
//     order (time must not go back across calls; a report stamped before the
//     site's now is handled at now):
//       QueueForInduction -> RobotAtInduction (a lane took it)
//       LoadOrderSet      -> InductionDone (totes loaded)
//       DriveTo           -> RobotArrived{robot, that site} (only there)
//       arrival at packing -> RobotUnloaded (totes off)
//       a robot that leaves a stop unbidden -> RobotLeft
//       RobotOutOfService / RobotBackInService, as out_of_service() below.
//     An event the controller refuses (it does not fit the robot's state) is
//     logged and counted (fleetpick_refused_events_total), and dropped.
//   - robot_position() is the last reported position (the WorldView answer,
//     and the dashboard's).
//   - out_of_service() lists robots that went out of service since the last
//     call (connection lost, silent past a timeout, a fatal error): the
//     controller re-queues their unpicked lines (controller/protocol.h,
//     RobotOutOfService). A robot that comes back is reported by a
//     RobotBackInService event from poll(); the controller then sends it to
//     packing or induction, and its earlier commands are void.
//   - pause() forwards an operator's request; the controller sees the robot's
//     reports as usual (a paused robot simply arrives later).
//   - Waking the site: an adapter with its own threads (MQTT callbacks) calls
//     the notify function it was given (set_notify) whenever poll() has
//     something new; an adapter without threads says when it will have
//     something by next_report_time(). The site's thread polls after every
//     wake-up and never busy-waits.
// Thread safety: all members but the notify function are called with the
// site's lock held, one at a time. notify() may be called from any thread
// but must not be called from inside apply(), poll() or pause() (they run
// under that lock; the site polls right after them anyway), nor while
// holding a lock that those take. Lifetime: the live site owns the adapter
// and destroys it before itself; the adapter's destructor stops its threads,
// and no notify() runs after it returns.
#pragma once

#include <functional>
#include <optional>
#include <string_view>
#include <vector>

#include "fleetpick/controller/protocol.h"
#include "fleetpick/core/ids.h"
#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"
#include "fleetpick/geometry/geometry.h"
#include "fleetpick/server/site_service.h"

namespace fleetpick::live {

// A robot's remaining stops as the controller plans them (RobotView::stops,
// the current or next one first) and the packing station its tour ends at
// (one of several, by stations.rule), for a fleet that is sent whole routes
// (the VDA 5050 horizon). Called under the site's lock.
struct RoutePlan {
  std::vector<SiteId> stops;
  std::optional<SiteId> packing;  // none: the robot is unknown
};
using PlanSource = std::function<RoutePlan(RobotId)>;

struct TimedEvent {
  Millis at{0};
  controller::Event event;
};

class RobotAdapter {
 public:
  virtual ~RobotAdapter() = default;

  // Robots the fleet has: their ids are 0..robot_count()-1 (the scenario's
  // robots.count must match).
  virtual int robot_count() const = 0;
  virtual void apply(Millis now, const controller::Command& command) = 0;
  virtual std::vector<TimedEvent> poll(Millis now) = 0;
  virtual Point2 robot_position(RobotId robot, Millis now) const = 0;
  // Robots that went out of service since the last call.
  virtual std::vector<RobotId> out_of_service() = 0;
  // An error naming the robot if it cannot be paused (e.g. offline).
  virtual Status pause(RobotId robot, bool paused) = 0;

  // Optional (see the contract above).
  virtual void set_notify(std::function<void()> notify) { (void)notify; }
  virtual void set_plan_source(PlanSource plan) { (void)plan; }
  virtual std::optional<Millis> next_report_time() const { return std::nullopt; }
  // What the vehicle reports of itself (GET /v1/robots' `vehicle`), if the
  // fleet knows.
  virtual std::optional<server::VehicleLink> vehicle_link(RobotId robot) const {
    (void)robot;
    return std::nullopt;
  }
  // Extra /metrics gauges of the fleet (message counters and the like).
  virtual std::vector<server::Gauge> metrics() const { return {}; }
  // For GET /v1/site's robots_mode ("vda5050", "scripted").
  virtual std::string_view name() const { return "external"; }
};

}  // namespace fleetpick::live
