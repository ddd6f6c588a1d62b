// The seam between the live site and a fleet of robots (`fleetpick serve
// --robots sim|vda5050`). The controller's robot commands go out through it;
// what the robots report comes back through it as controller events.
//
// The simulated fleet (--robots sim) is the robot half of sim::World, which
// the live site drives on the site clock; it already speaks this protocol
// directly (controller/protocol.h). A real fleet (the VDA 5050 master
// control, its own issue) implements RobotAdapter:
//   - apply() is given every robot command (DriveTo, LeaveStop,
//     QueueForInduction, Park, LoadOrderSet) in the order the controller
//     emitted them, on the site's thread; it must not block (publish and
//     return).
//   - poll() returns what the robots reported since the last call, as
//     controller events stamped with the site time they happened at
//     (RobotArrived, RobotAtInduction, InductionDone, RobotUnloaded,
//     RobotLeft), in order. Time must not go back across calls.
//   - robot_position() is the last reported position: the WorldView answer.
//   - An out-of-service robot (connection lost, fatal error) is reported by
//     out_of_service(); the live site then re-queues its unpicked lines.
//   - pause()/resume() forward an operator's request; the controller sees
//     the robot's reports as usual.
// Thread safety: all members are called from the site's thread only.
#pragma once

#include <optional>
#include <vector>

#include "fleetpick/controller/protocol.h"
#include "fleetpick/core/ids.h"
#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"
#include "fleetpick/geometry/geometry.h"

namespace fleetpick::live {

struct TimedEvent {
  Millis at{0};
  controller::Event event;
};

class RobotAdapter {
 public:
  virtual ~RobotAdapter() = default;

  // Robots the fleet has: their ids are 0..robot_count()-1.
  virtual int robot_count() const = 0;
  virtual void apply(Millis now, const controller::Command& command) = 0;
  virtual std::vector<TimedEvent> poll(Millis now) = 0;
  virtual Point2 robot_position(RobotId robot, Millis now) const = 0;
  // Robots that went out of service since the last call.
  virtual std::vector<RobotId> out_of_service() = 0;
  // An error naming the robot if it cannot be paused (e.g. offline).
  virtual Status pause(RobotId robot, bool paused) = 0;
};

}  // namespace fleetpick::live
