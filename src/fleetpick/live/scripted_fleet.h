// A fleet that is not sim::World: robots that carry out the controller's
// commands by a fixed script on the site clock, behind the RobotAdapter seam
// (robot_adapter.h). It is the second implementation of that seam (the VDA
// 5050 master is the third), for tests and demos of a live site whose robots
// the world does not simulate.
//
// The script: a robot drives in a straight line along SiteModel distances at
// a constant speed (the grid route's length, not its shape); a lane is free
// at once (QueueForInduction -> RobotAtInduction at the same time); loading
// takes induction_time (LoadOrderSet -> InductionDone), unloading unload_time
// after it reaches packing (RobotUnloaded). Park, LeaveStop and RobotTakenOut
// need nothing (a DriveTo follows a LeaveStop). Nothing is random.
//
// Operator and fault hooks (take_out, bring_back) stand for a robot whose
// connection drops and comes back: take_out freezes it where it is, drops
// what it was about to report and lists it in out_of_service(); bring_back
// reports RobotBackInService at the nearer end of the drive it was on. A
// paused robot (pause()) reports nothing and does not move until resumed;
// its pending reports then come as late as it was paused. A pause starts and
// ends at the last site time the fleet was given (apply() or poll()).
// press_pause_button stands for the vehicle's own pause switch: the same
// pause, which pause(robot, false) ends too (as VDA 5050's stopPause does).
// vehicle_link reports each robot as a vehicle would: online or offline,
// driving, paused, heard from at the last site time it was given.
//
// Thread safety: every member may be called from any thread (one mutex).
// The hooks call the notify function (set_notify) after releasing it.
#pragma once

#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <vector>

#include "fleetpick/live/robot_adapter.h"
#include "fleetpick/site/site_model.h"

namespace fleetpick::live {

struct ScriptedFleetOptions {
  double speed_mps = 1.0;
  Millis induction_time{10'000};
  Millis unload_time{10'000};
};

class ScriptedFleet final : public RobotAdapter {
 public:
  // Robots 0..robots-1, parked at the induction station. `site` must outlive
  // the fleet. Errors name the option.
  static Result<std::unique_ptr<ScriptedFleet>> create(const SiteModel& site, int robots,
                                                       ScriptedFleetOptions options);

  // ---- RobotAdapter ----
  int robot_count() const override;
  void apply(Millis now, const controller::Command& command) override;
  std::vector<TimedEvent> poll(Millis now) override;
  Point2 robot_position(RobotId robot, Millis now) const override;
  std::vector<RobotId> out_of_service() override;
  Status pause(RobotId robot, bool paused) override;
  void set_notify(std::function<void()> notify) override;
  std::optional<Millis> next_report_time() const override;
  std::optional<server::VehicleLink> vehicle_link(RobotId robot) const override;
  std::string_view name() const override { return "scripted"; }

  // ---- hooks ----
  // The robot's link drops: an Error if it is unknown or out already.
  Status take_out(RobotId robot);
  // It is back: an Error unless take_out() took it out.
  Status bring_back(RobotId robot);
  // Someone pressed the robot's own pause button: an Error if it is
  // unknown, offline or paused already.
  Status press_pause_button(RobotId robot);
  bool paused(RobotId robot) const;
  // Commands it was given so far (RobotTakenOut included), for tests.
  size_t commands_applied(RobotId robot) const;

 private:
  struct Robot {
    uint32_t site = 0;  // where it stands, or where its drive started
    bool driving = false;
    uint32_t to = 0;
    Millis start{0}, end{0};
    bool paused = false;
    Millis paused_at{0};
    bool out = false;
    std::deque<TimedEvent> reports;  // due in time order
    size_t commands = 0;
  };
  ScriptedFleet(const SiteModel& site, int robots, ScriptedFleetOptions options);
  Millis travel(uint32_t from, uint32_t to) const;
  Point2 position_locked(const Robot& robot, Millis now) const;
  // An Error naming the fleet's range unless `robot` is one of its robots.
  Status check_robot(RobotId robot) const;
  void notify();

  const SiteModel& site_;
  ScriptedFleetOptions options_;
  mutable std::mutex mu_;
  std::vector<Robot> robots_;
  std::vector<RobotId> went_out_;
  Millis last_now_{0};
  std::function<void()> notify_;
};

}  // namespace fleetpick::live
