#include "fleetpick/server/decisions.h"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "fleetpick/server/json_io.h"
#include "fleetpick/server/log.h"

namespace fleetpick::server {

using nlohmann::json;

namespace {

std::string ids_text(const std::vector<OrderId>& ids) {
  std::string text;
  for (const OrderId id : ids) text += fmt::format("{}{}", text.empty() ? "" : ",", id.value);
  return text;
}

}  // namespace

void DecisionRecorder::record(const SkipDecision& skip) {
  json candidates = json::array();
  std::string scores;
  for (const auto& c : skip.candidates) {
    candidates.push_back({{"fiducial", c.fiducial.value}, {"score", c.score}});
    scores += fmt::format("{}{}:{:.6g}", scores.empty() ? "" : ",", c.fiducial.value, c.score);
  }
  logger_.info(LogLine("skip")
                   .kv("at", format_timestamp(skip.at))
                   .kv("robot", skip.robot.value)
                   .kv("label", skip.robot_label)
                   .kv("from", skip.from.fiducial.value)
                   .kv("to", skip.to.fiducial.value)
                   .kv("dwell_ms", skip.dwell.count())
                   .kv("max_dwell_ms", skip.max_dwell.count())
                   .kv("rule", to_string(skip.rule))
                   .kv("reason", skip.reason)
                   .kv("scores", scores)
                   .str());
  hub_.publish(skip.at, EventKind::kSkip,
               dump_json({{"at", format_timestamp(skip.at)},
                          {"robot_id", skip.robot.value},
                          {"robot_label", skip.robot_label},
                          {"from", to_json(skip.from)},
                          {"to", to_json(skip.to)},
                          {"dwell_ms", skip.dwell.count()},
                          {"max_dwell_ms", skip.max_dwell.count()},
                          {"rule", to_string(skip.rule)},
                          {"reason", skip.reason},
                          {"candidates", std::move(candidates)}}));
}

void DecisionRecorder::record(const OrderSetAssigned& a) {
  logger_.info(LogLine("assignment")
                   .kv("at", format_timestamp(a.at))
                   .kv("robot", a.robot.value)
                   .kv("label", a.robot_label)
                   .kv("orders", ids_text(a.orders))
                   .kv("stops", a.stops)
                   .str());
  json orders = json::array();
  for (const OrderId id : a.orders) orders.push_back(id.value);
  hub_.publish(a.at, EventKind::kAssignment,
               dump_json({{"at", format_timestamp(a.at)},
                          {"robot_id", a.robot.value},
                          {"robot_label", a.robot_label},
                          {"orders", std::move(orders)},
                          {"stops", a.stops}}));
}

void DecisionRecorder::record(const PickerDispatched& d) {
  logger_.info(LogLine("dispatch")
                   .kv("at", format_timestamp(d.at))
                   .kv("picker", d.picker.value)
                   .kv("picker_label", d.picker_label)
                   .kv("robot", d.robot.value)
                   .kv("robot_label", d.robot_label)
                   .kv("walk_m", d.walk_m)
                   .kv("reason", d.reason)
                   .str());
  hub_.publish(d.at, EventKind::kDispatch,
               dump_json({{"at", format_timestamp(d.at)},
                          {"picker_id", d.picker.value},
                          {"picker_label", d.picker_label},
                          {"robot_id", d.robot.value},
                          {"robot_label", d.robot_label},
                          {"walk_m", d.walk_m},
                          {"reason", d.reason}}));
}

void DecisionRecorder::record(const PickConfirmed& p) {
  logger_.info(LogLine("pick_confirmed")
                   .kv("at", format_timestamp(p.at))
                   .kv("picker", p.picker.value)
                   .kv("robot", p.robot.value)
                   .kv("order", p.order.value)
                   .kv("line", p.line.value)
                   .kv("sku", p.sku)
                   .kv("quantity", p.quantity)
                   .kv("dwell_ms", p.dwell.count())
                   .str());
  hub_.publish(p.at, EventKind::kPickConfirmed,
               dump_json({{"at", format_timestamp(p.at)},
                          {"picker_id", p.picker.value},
                          {"robot_id", p.robot.value},
                          {"order_id", p.order.value},
                          {"line_id", p.line.value},
                          {"sku", p.sku},
                          {"quantity", p.quantity},
                          {"dwell_ms", p.dwell.count()}}));
}

void DecisionRecorder::record(const ShortReported& s) {
  logger_.info(LogLine("short_reported")
                   .kv("at", format_timestamp(s.at))
                   .kv("picker", s.picker.value)
                   .kv("robot", s.robot.value)
                   .kv("order", s.order.value)
                   .kv("line", s.line.value)
                   .kv("sku", s.sku)
                   .kv("quantity", s.quantity)
                   .kv("picked_quantity", s.picked_quantity)
                   .kv("reason", s.reason)
                   .str());
  hub_.publish(s.at, EventKind::kShortReported,
               dump_json({{"at", format_timestamp(s.at)},
                          {"picker_id", s.picker.value},
                          {"robot_id", s.robot.value},
                          {"order_id", s.order.value},
                          {"line_id", s.line.value},
                          {"sku", s.sku},
                          {"quantity", s.quantity},
                          {"picked_quantity", s.picked_quantity},
                          {"reason", s.reason}}));
}

void DecisionRecorder::record(const RobotStateChanged& c) {
  logger_.debug(LogLine("robot_state")
                    .kv("at", format_timestamp(c.at))
                    .kv("robot", c.robot.value)
                    .kv("label", c.robot_label)
                    .kv("from", to_string(c.from))
                    .kv("to", to_string(c.to))
                    .str());
  hub_.publish(c.at, EventKind::kRobotState,
               dump_json({{"at", format_timestamp(c.at)},
                          {"robot_id", c.robot.value},
                          {"robot_label", c.robot_label},
                          {"from", to_string(c.from)},
                          {"to", to_string(c.to)}}));
}

void DecisionRecorder::record(const OrderStateChanged& c) {
  logger_.debug(LogLine("order_state")
                    .kv("at", format_timestamp(c.at))
                    .kv("order", c.order.value)
                    .kv("external_id", c.external_id)
                    .kv("from", to_string(c.from))
                    .kv("to", to_string(c.to))
                    .str());
  hub_.publish(c.at, EventKind::kOrderState,
               dump_json({{"at", format_timestamp(c.at)},
                          {"order_id", c.order.value},
                          {"external_id", c.external_id},
                          {"from", to_string(c.from)},
                          {"to", to_string(c.to)},
                          {"lines_short", c.lines_short},
                          {"units_short", c.units_short}}));
}

void DecisionRecorder::record(const SiteSnapshot& s) {
  json robots = json::array();
  for (const auto& r : s.robots) robots.push_back(to_json(r));
  json pickers = json::array();
  for (const auto& p : s.pickers) pickers.push_back(to_json(p));
  hub_.publish(s.at, EventKind::kSnapshot,
               dump_json({{"at", format_timestamp(s.at)},
                          {"kpis", to_json(s.kpis)},
                          {"robots", std::move(robots)},
                          {"pickers", std::move(pickers)}}));
  hub_.publish(s.at, EventKind::kFleet, fleet_json(s));
}

// The snapshot in columns (FleetEvent in docs/api/openapi.yaml): what the
// dashboard draws, about 20 bytes a robot instead of some 300, so that a
// 1,000-robot site streams well under 200 kB/s at two snapshots a second.
// Positions in decimetres; dwell_ms is how long the robot has dwelt at `at`
// (-1: not dwelling); stop and heading_to are ids or -1.
std::string fleet_json(const SiteSnapshot& s) {
  const auto dm = [](double metres) { return static_cast<int64_t>(std::lround(metres * 10.0)); };
  json states = json::array();
  for (int i = 0; i < kRobotStateCount; ++i)
    states.push_back(to_string(static_cast<RobotState>(i)));
  json r_state = json::array(), r_x = json::array(), r_y = json::array(), r_dwell = json::array(),
       r_stop = json::array();
  for (const RobotView& r : s.robots) {
    r_state.push_back(static_cast<int>(r.state));
    r_x.push_back(dm(r.x));
    r_y.push_back(dm(r.y));
    r_dwell.push_back(r.dwell_started_at ? (s.at - *r.dwell_started_at).count() : int64_t{-1});
    r_stop.push_back(r.current_stop ? static_cast<int64_t>(r.current_stop->fiducial.value)
                                    : int64_t{-1});
  }
  json picker_states = json::array();
  for (int i = 0; i <= static_cast<int>(PickerState::kAtStation); ++i)
    picker_states.push_back(to_string(static_cast<PickerState>(i)));
  json p_state = json::array(), p_x = json::array(), p_y = json::array(), p_zone = json::array(),
       p_to = json::array();
  for (const PickerView& p : s.pickers) {
    p_state.push_back(static_cast<int>(p.state));
    p_x.push_back(p.position ? json(dm(p.position->x)) : json(nullptr));
    p_y.push_back(p.position ? json(dm(p.position->y)) : json(nullptr));
    p_zone.push_back(p.zone ? static_cast<int64_t>(p.zone->value) : int64_t{-1});
    p_to.push_back(p.heading_to ? static_cast<int64_t>(p.heading_to->value) : int64_t{-1});
  }
  return dump_json({{"at", format_timestamp(s.at)},
                    {"kpis", to_json(s.kpis)},
                    {"robots",
                     {{"states", std::move(states)},
                      {"state", std::move(r_state)},
                      {"x_dm", std::move(r_x)},
                      {"y_dm", std::move(r_y)},
                      {"dwell_ms", std::move(r_dwell)},
                      {"stop", std::move(r_stop)}}},
                    {"pickers",
                     {{"states", std::move(picker_states)},
                      {"state", std::move(p_state)},
                      {"x_dm", std::move(p_x)},
                      {"y_dm", std::move(p_y)},
                      {"zone", std::move(p_zone)},
                      {"heading_to", std::move(p_to)}}}});
}

}  // namespace fleetpick::server
