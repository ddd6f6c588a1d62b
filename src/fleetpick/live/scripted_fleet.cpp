#include "fleetpick/live/scripted_fleet.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <utility>

namespace fleetpick::live {

namespace ctl = fleetpick::controller;

Result<std::unique_ptr<ScriptedFleet>> ScriptedFleet::create(const SiteModel& site, int robots,
                                                             ScriptedFleetOptions options) {
  if (robots < 1)
    return Error{fmt::format("scripted fleet: robots: expected >= 1, got {}", robots)};
  if (!std::isfinite(options.speed_mps) || options.speed_mps <= 0)
    return Error{fmt::format("scripted fleet: speed_mps: expected a finite speed > 0, got {}",
                             options.speed_mps)};
  if (options.induction_time < Millis{0} || options.unload_time < Millis{0})
    return Error{"scripted fleet: induction_time, unload_time: expected >= 0 ms"};
  return std::unique_ptr<ScriptedFleet>(new ScriptedFleet(site, robots, options));
}

ScriptedFleet::ScriptedFleet(const SiteModel& site, int robots, ScriptedFleetOptions options)
    : site_(site), options_(options), robots_(static_cast<size_t>(robots)) {
  for (Robot& robot : robots_) robot.site = static_cast<uint32_t>(site.induction_site());
}

int ScriptedFleet::robot_count() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(robots_.size());
}

Millis ScriptedFleet::travel(uint32_t from, uint32_t to) const {
  const double metres = site_.distance(from, to);
  return Millis{static_cast<int64_t>(std::ceil(metres / options_.speed_mps * 1000.0 - 1e-9))};
}

void ScriptedFleet::apply(Millis now, const ctl::Command& command) {
  std::lock_guard lock(mu_);
  last_now_ = std::max(last_now_, now);
  std::visit(
      [&](const auto& c) {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, ctl::QueueForInduction> ||
                      std::is_same_v<C, ctl::LoadOrderSet> || std::is_same_v<C, ctl::DriveTo> ||
                      std::is_same_v<C, ctl::Park> || std::is_same_v<C, ctl::LeaveStop> ||
                      std::is_same_v<C, ctl::RobotTakenOut>) {
          if (c.robot.value >= robots_.size()) return;
          Robot& robot = robots_[c.robot.value];
          ++robot.commands;
          if (robot.out) return;  // nobody listens
          if constexpr (std::is_same_v<C, ctl::QueueForInduction>) {
            robot.reports.push_back(TimedEvent{now, ctl::RobotAtInduction{c.robot}});
          } else if constexpr (std::is_same_v<C, ctl::LoadOrderSet>) {
            robot.reports.push_back(
                TimedEvent{now + options_.induction_time, ctl::InductionDone{c.robot}});
          } else if constexpr (std::is_same_v<C, ctl::DriveTo>) {
            robot.driving = true;
            robot.to = c.site.value;
            robot.start = now;
            robot.end = now + travel(robot.site, robot.to);
            robot.reports.push_back(TimedEvent{robot.end, ctl::RobotArrived{c.robot, c.site}});
            if (c.destination == ctl::Destination::kPacking)
              robot.reports.push_back(
                  TimedEvent{robot.end + options_.unload_time, ctl::RobotUnloaded{c.robot}});
          }
        }
      },
      command);
}

std::vector<TimedEvent> ScriptedFleet::poll(Millis now) {
  std::lock_guard lock(mu_);
  last_now_ = std::max(last_now_, now);
  std::vector<TimedEvent> due;
  for (Robot& robot : robots_) {
    if (robot.paused) continue;
    while (!robot.reports.empty() && robot.reports.front().at <= now) {
      TimedEvent report = std::move(robot.reports.front());
      robot.reports.pop_front();
      if (std::holds_alternative<ctl::RobotArrived>(report.event)) {
        robot.site = robot.to;
        robot.driving = false;
      }
      due.push_back(std::move(report));
    }
  }
  // Each robot's reports are in time order already; merge the robots'.
  std::stable_sort(due.begin(), due.end(),
                   [](const TimedEvent& a, const TimedEvent& b) { return a.at < b.at; });
  return due;
}

Point2 ScriptedFleet::position_locked(const Robot& robot, Millis now) const {
  if (robot.paused) now = robot.paused_at;
  if (!robot.driving || robot.end <= robot.start) return site_.point(robot.site);
  const double f = std::clamp(static_cast<double>((now - robot.start).count()) /
                                  static_cast<double>((robot.end - robot.start).count()),
                              0.0, 1.0);
  const Point2 a = site_.point(robot.site), b = site_.point(robot.to);
  return Point2{a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f};
}

Point2 ScriptedFleet::robot_position(RobotId robot, Millis now) const {
  std::lock_guard lock(mu_);
  if (robot.value >= robots_.size()) return site_.point(site_.induction_site());
  return position_locked(robots_[robot.value], now);
}

std::vector<RobotId> ScriptedFleet::out_of_service() {
  std::lock_guard lock(mu_);
  return std::exchange(went_out_, {});
}

Status ScriptedFleet::check_robot(RobotId id) const {
  if (id.value < robots_.size()) return {};
  return Error{fmt::format("robot {}: the fleet has robots 0 to {}", id.value, robots_.size() - 1)};
}

Status ScriptedFleet::pause(RobotId id, bool paused) {
  std::lock_guard lock(mu_);
  if (Status known = check_robot(id); !known) return known;
  Robot& robot = robots_[id.value];
  if (robot.out) return Error{fmt::format("robot {} is offline: it cannot be paused", id.value)};
  if (robot.paused == paused) return {};
  if (paused) {
    robot.paused = true;
    robot.paused_at = last_now_;
    return {};
  }
  // Everything it was about to do comes as late as it stood still.
  const Millis held = last_now_ - robot.paused_at;
  robot.paused = false;
  for (TimedEvent& report : robot.reports) report.at += held;
  if (robot.driving) {
    robot.start += held;
    robot.end += held;
  }
  return {};
}

void ScriptedFleet::set_notify(std::function<void()> notify) {
  std::lock_guard lock(mu_);
  notify_ = std::move(notify);
}

std::optional<Millis> ScriptedFleet::next_report_time() const {
  std::lock_guard lock(mu_);
  std::optional<Millis> next;
  for (const Robot& robot : robots_) {
    if (robot.paused || robot.out || robot.reports.empty()) continue;
    if (!next || robot.reports.front().at < *next) next = robot.reports.front().at;
  }
  return next;
}

Status ScriptedFleet::take_out(RobotId id) {
  {
    std::lock_guard lock(mu_);
    if (Status known = check_robot(id); !known) return known;
    Robot& robot = robots_[id.value];
    if (robot.out) return Error{fmt::format("robot {} is out of service already", id.value)};
    if (robot.driving) {
      // It stops where it is; it counts as at the nearer end of its drive.
      const Millis at = robot.paused ? robot.paused_at : last_now_;
      const double span = static_cast<double>((robot.end - robot.start).count());
      const double f = span <= 0 ? 1.0 : static_cast<double>((at - robot.start).count()) / span;
      if (f >= 0.5) robot.site = robot.to;
      robot.driving = false;
    }
    robot.out = true;
    robot.paused = false;
    robot.reports.clear();
    went_out_.push_back(id);
  }
  notify();
  return {};
}

Status ScriptedFleet::bring_back(RobotId id) {
  {
    std::lock_guard lock(mu_);
    if (id.value >= robots_.size() || !robots_[id.value].out)
      return Error{fmt::format("robot {}: expected a robot taken out", id.value)};
    Robot& robot = robots_[id.value];
    robot.out = false;
    robot.reports.push_back(TimedEvent{last_now_, ctl::RobotBackInService{id, SiteId{robot.site}}});
  }
  notify();
  return {};
}

Status ScriptedFleet::press_pause_button(RobotId id) {
  {
    std::lock_guard lock(mu_);
    if (Status known = check_robot(id); !known) return known;
    Robot& robot = robots_[id.value];
    if (robot.out || robot.paused)
      return Error{
          fmt::format("robot {} is {}", id.value, robot.out ? "offline" : "paused already")};
    robot.paused = true;
    robot.paused_at = last_now_;
  }
  notify();
  return {};
}

std::optional<server::VehicleLink> ScriptedFleet::vehicle_link(RobotId id) const {
  std::lock_guard lock(mu_);
  if (id.value >= robots_.size()) return std::nullopt;
  const Robot& robot = robots_[id.value];
  server::VehicleLink link;
  link.serial = fmt::format("scripted-{}", id.value);
  link.connection = robot.out ? "offline" : "online";
  link.in_service = !robot.out;
  if (robot.out) link.out_reason = "taken out";
  link.driving = robot.driving && !robot.paused;
  link.paused = robot.paused;
  link.last_heard = last_now_;
  return link;
}

bool ScriptedFleet::paused(RobotId id) const {
  std::lock_guard lock(mu_);
  return id.value < robots_.size() && robots_[id.value].paused;
}

size_t ScriptedFleet::commands_applied(RobotId id) const {
  std::lock_guard lock(mu_);
  return id.value < robots_.size() ? robots_[id.value].commands : 0;
}

void ScriptedFleet::notify() {
  std::function<void()> notify;
  {
    std::lock_guard lock(mu_);
    notify = notify_;
  }
  if (notify) notify();
}

}  // namespace fleetpick::live
