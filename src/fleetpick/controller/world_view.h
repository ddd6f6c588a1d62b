// What the controller asks the world about things in motion, read-only.
// The controller knows where everything stands still: a parked or dwelling
// robot at its site, an idle picker where it was last sent (or logged in, or
// was last seen: PickerSeen), a picking one at its robot. How far a driving
// robot or a walking picker has got, how long a walk or a service still
// takes, and the order rate, only the world knows.
//
// The simulated world answers exactly (sim/world.cpp). A live world
// answers with estimates: a walking picker's position is typically
// interpolated from where it set off towards the robot it was sent to, at the
// configured walking speed (docs/server.md, "What a live world must supply").
// The controller's decisions are only as good as these answers.
//
// Called only from inside Controller::handle, with the `now` of the event
// being handled, and only about robots the controller has sent driving
// (robot_position) and pickers it has sent walking (picker_position,
// picker_distance_to, picker_time_to_arrival) or picking
// (picker_service_remaining). Every method must be cheap and must not call
// back into the controller.
#pragma once

#include "fleetpick/core/ids.h"
#include "fleetpick/core/time.h"
#include "fleetpick/geometry/geometry.h"
#include "fleetpick/site/site_model.h"

namespace fleetpick::controller {

class WorldView {
 public:
  virtual ~WorldView() = default;

  // Where the robot is (on its way: between the site it left and the one it
  // drives to).
  virtual Point2 robot_position(RobotId robot, Millis now) const = 0;
  // Where the picker is.
  virtual Point2 picker_position(PickerId picker, Millis now) const = 0;
  // Metres the picker would walk from where it is to `site` (a walking
  // picker may turn back or go on through its destination).
  virtual double picker_distance_to(PickerId picker, SiteId site, Millis now) const = 0;
  // Until the picker ends the walk in progress (0 when it is not walking).
  virtual Millis picker_time_to_arrival(PickerId picker, Millis now) const = 0;
  // Until the picker finishes the service in progress (0 when not picking).
  virtual Millis picker_service_remaining(PickerId picker, Millis now) const = 0;
  // Orders per hour the site expects now (the adaptive dwell limit's load);
  // 0 when unknown.
  virtual double order_rate_per_hour(Millis now) const = 0;
};

}  // namespace fleetpick::controller
